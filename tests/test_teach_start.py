"""Where teaching starts and when it stops, against truths known in closed form: an uncertain prediction started from
only where its flight is certified (and then closer than the goal's own plan), the step of eq (27) scaled by the
plant's measured response where it is steep, a hit left unconfirmed only where the cell's confirmations say a repeat
lands; and the certifier itself on the sorting demo's compiled throws."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cell.learn import LearnOptions, Observation, TargetTolerance, learn
from cell.learn.carryover import tolerance_vector
from cell.learn.teach import Teacher, TeachOptions

from conftest import PAPER_GOAL, hand_model
from fakes import BIAS, AffinePlant, fake_plan
from test_local_linear import TwoSidedPlant, floor_goals, two_sided_field

PLACE = TeachOptions().placement
PLACE_TOL = tolerance_vector(PLACE)
ROOT = Path(__file__).resolve().parents[1]


class Blocked:
    """A stand-in for the cell's clearance: a flight thrown at a goal beyond ``x_from`` m "hits" something."""

    def __init__(self, x_from: float):
        self.x_from, self.asked, self.refused = x_from, [], []

    def for_goal(self, goal):
        def certify(plan):
            self.asked.append(plan.goal)
            if goal[0] > self.x_from:
                self.refused.append(plan.goal)
                return "its planned flight hits the stand-in"
            return None
        return certify


def teach_floor(certifier: Blocked | None, seed: int = 0):
    """Every goal of the synthetic two-sided floor taught in order: (goal, teaching, first throw's error) each."""
    teacher, plant = Teacher(), TwoSidedPlant(seed)
    out = []
    for g in floor_goals():
        teaching = teacher.teach(hand_model(), g, plant, fake_plan, None if certifier is None else certifier.for_goal(g))
        if teaching.run is not None:
            first = teaching.run.trials[0].observation.measured - g
        else:
            obs = plant(teaching.plan, 1)
            teacher.add(teaching.start, obs.measured, obs.measured_std, goal=g)
            first = obs.measured - g
        out.append((g, teaching, first))
    return out, plant.throws


def test_an_uncertain_prediction_is_started_from_only_when_certified_and_then_lands_closer_than_the_goal():
    without, throws_without = teach_floor(None)
    blocked = Blocked(x_from=0.9)  # the far right of the cell is "in the way" (beyond the rise)
    with_, throws_with = teach_floor(blocked)
    uncertain = [(g, t, first) for g, t, first in with_ if t.started == "uncertain prediction"]
    assert len(uncertain) >= 2
    for g, t, first in uncertain:
        assert g[0] <= blocked.x_from  # never thrown from a start the certifier refused
        # the truth: the goal's own plan lands c(z) short; the uncertain start lands closer, in tolerances
        assert np.max(np.abs(first) / PLACE_TOL) < np.max(np.abs(two_sided_field(g)) / PLACE_TOL)
    refused = [t for _, t, _ in with_ if t.note]
    assert blocked.refused and all(t.started == "goal" and "stand-in" in t.note for t in refused)
    # the same nests taught without a certifier started from the goal: their first throws missed by several times more
    ratio = lambda first: np.max(np.abs(first) / PLACE_TOL)  # noqa: E731
    index = [k for k, (_, t, _) in enumerate(with_) if t.started == "uncertain prediction"]
    assert all(without[k][1].started == "goal" for k in index)
    assert np.mean([ratio(with_[k][2]) for k in index]) < np.mean([ratio(without[k][2]) for k in index]) / 3
    assert throws_with <= throws_without + 2  # and it costs no more throws than a miss from the goal (here ±1)
    assert all(t.started != "uncertain prediction" for _, t, _ in without)  # no certifier: no uncertain start


def test_a_plant_twice_as_steep_as_eq_27_assumes_is_learned_by_its_measured_response():
    """The floor job's nest floor_8[2]: the landing moved twice as far as the virtual goal, so with K = I the error
    flipped sign at the same size every trial (e ↦ −e) and never grew enough to halve the gain."""
    plant = AffinePlant(PAPER_GOAL, BIAS, slope=2.0)
    paper = learn(hand_model(), PAPER_GOAL, plant, fake_plan, LearnOptions(secant_min_step=np.inf))
    assert not paper.converged and len(paper.trials) == 10  # the swing: K = I alone never gets there
    e = [t.error_measured.vector for t in paper.trials]
    np.testing.assert_allclose(e[1], -e[0], rtol=1e-9)
    run = learn(hand_model(), PAPER_GOAL, plant, fake_plan)
    assert run.converged and len(run.trials) <= 4
    # the secant K = 1/2 steps to the exact virtual goal: z = z_d + 2 (ẑ − z_d) + b = z_d at ẑ = z_d − b/2
    np.testing.assert_allclose(run.trials[2].virtual_goal, PAPER_GOAL - BIAS / 2, atol=1e-12)
    # a plant answering less than one for one keeps the paper's gain (no step raised on noise)
    weak = learn(hand_model(), PAPER_GOAL, AffinePlant(PAPER_GOAL, BIAS, slope=0.5), fake_plan, LearnOptions(max_trials=20))
    steps = np.diff([t.virtual_goal for t in weak.trials], axis=0)
    np.testing.assert_allclose(steps[1:], [t.error_measured.vector for t in weak.trials[1:len(steps)]], atol=1e-12)


class RepeatPlant:
    """z = ẑ − b with a seeded scatter of ``scatter`` × the learning tolerance per throw (a repeat lands within it)."""

    def __init__(self, scatter: float, seed: int = 0):
        self.rng, self.scatter = np.random.default_rng(seed), scatter
        self.tol = tolerance_vector(TargetTolerance())

    def __call__(self, plan, trial):
        z = np.asarray(plan.goal, float) - BIAS + self.rng.normal(scale=self.scatter * self.tol / 2)
        return Observation(True, z, np.full(4, 1e-6), z, "held")


@pytest.mark.parametrize("scatter, confirmed", [(0.05, False), (0.6, True)])
def test_a_hit_goes_unconfirmed_only_where_the_cells_confirmations_say_a_repeat_lands(scatter, confirmed):
    # every goal learned with trials (no skip), from the goal (no start from a prediction)
    teacher = Teacher(TeachOptions(min_goals=10**6, start_ratio=0.0, significance=np.inf))
    plant = RepeatPlant(scatter)
    goals = [PAPER_GOAL + [0.01 * k, 0, 0, 0] for k in range(8)]
    runs = [teacher.teach(hand_model(), g, plant, fake_plan).run for g in goals]
    assert all(r.converged for r in runs)
    assert all(len(r.trials) == 3 for r in runs[:3])  # a miss, a hit, its confirmation until 3 confirmations are seen
    later = [len(r.trials) for r in runs[3:]]
    assert (min(later) == 3) if confirmed else (max(later) == 2)
    if not confirmed:  # and the unconfirmed hits were within tolerance by the margin the record asked for
        assert all(r.trials[-1].error_measured.ratio(TargetTolerance()) <= teacher.confirm_within() for r in runs[3:])


@pytest.fixture(scope="module")
def sort_three():
    from cell.task.compile.compiler import compile_job
    from cell.task.compile.job import load_job

    job = load_job(ROOT / "tasks" / "sort_three.yaml")
    return job, compile_job(job)


def test_the_certifier_clears_every_compiled_throw_and_refuses_a_flight_into_another_pallet(sort_three):
    """Each compiled throw is certified clear for its own nest, and refused for another's: thrown for pallet_B[0],
    the plan that ends in pallet_A[0]'s pocket comes down into pallet_A, within the job's margin of its floor — the
    shape of the throw that hit pallet_A (a correction carried from a throw unlike this one)."""
    from cell.run.certify import FlightCertifier
    from cell.task.files.nominal import throw_model

    job, compiled = sort_three
    goals = [g for g in compiled.goals if g.feasible]
    assert len(goals) == 3 and len({g.target for g in goals}) == 3
    certifiers = {g.target: FlightCertifier.for_goal(job, g, throw_model(job.layout, job.parts[g.part], g.resting_pose))
                  for g in goals}
    for g in goals:
        assert certifiers[g.target](g.plan) is None  # the compiler certified it, the parts before it placed: clear here
        for target, certify in certifiers.items():
            if target != g.target:
                why = certify(g.plan)
                assert why is not None and f"hits {g.target.split('[')[0]}" in why

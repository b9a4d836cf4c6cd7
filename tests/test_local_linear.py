"""The carried-over correction across a cell with two regimes: a local linear fit whose σ is honest where the
cell changes, against a known correction field; the shared-hyperparameter GP on the same throws for contrast."""

from __future__ import annotations

import numpy as np

from cell.learn import Observation, TargetTolerance
from cell.learn.carryover import CorrectionModel, tolerance_vector
from cell.learn.local_linear import LocalLinearModel
from cell.learn.teach import Teacher, TeachOptions

from conftest import hand_model
from fakes import fake_plan

PLACE = TeachOptions().placement
PLACE_TOL = tolerance_vector(PLACE)


def two_sided_field(z: np.ndarray) -> np.ndarray:
    """A correction like the floor job's (tools/bench_run.py): left of the arm a gentle trend, right of it another
    offset that rises steeply from 0.75 to 0.95 m out and is flat beyond (the job's, measured: 50, 53, 61, 81, 84 mm
    at 0.62, 0.70, 0.80, 0.88, 0.96 m) [m, m, rad, m/s]."""
    x = z[0]
    if x < 0:
        return np.array([-0.042 - 0.004 * x, 0.030 * (x + 1.1), np.radians(4.6 + 1.5 * (x + 1.1)), -0.01 + 0.02 * (x + 1.1)])
    step = 1.0 / (1.0 + np.exp(-(x - 0.84) / 0.035))
    return np.array([-0.027 + 0.025 * step, 0.050 + 0.035 * step, np.radians(9.2 + 6.0 * step), 0.05 + 0.05 * step])


def floor_goals() -> np.ndarray:
    """Nests at 84 mm pitch 1 m below the pivot, left of the arm outermost first, then the right from the arm out."""
    x = np.concatenate([np.arange(-1.6, -0.5, 0.084), np.arange(0.62, 1.6, 0.084)])
    return np.stack([x, np.full(x.size, -0.992), np.full(x.size, np.pi), -5.4 + 0.1 * np.abs(x)], axis=1)


class TwoSidedPlant:
    """Planned for ẑ, the part goes to z with ẑ − z = c(z), measured with a seeded camera error."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)
        self.throws = 0

    def __call__(self, plan, trial):
        self.throws += 1
        v = np.asarray(plan.goal, float)
        z = v.copy()
        for _ in range(60):  # z = v − c(z): a contraction (the steepest slope of c is ~0.6 in x)
            z = v - two_sided_field(z)
        measured = z + self.rng.normal(scale=[2e-4, 2e-4, 3e-4, 1e-3])
        return Observation(True, measured, np.array([2e-4, 2e-4, 3e-4, 1e-3]), z, "held")


def teach_the_floor(model=None, seed=0):
    """Every goal taught in order; (goal, prediction, first throw's |error|, no trial) each, and the plant's throws."""
    teacher, plant = Teacher(model=model), TwoSidedPlant(seed)
    out = []
    for g in floor_goals():
        teaching = teacher.teach(hand_model(), g, plant, fake_plan)
        if teaching.run is not None:
            first = teaching.run.trials[0].observation.measured - g
        else:  # no trial: the production throw is the first, and it teaches the goals after it
            obs = plant(teaching.plan, 1)
            teacher.add(teaching.start, obs.measured, obs.measured_std, goal=g)
            first = obs.measured - g
        out.append((g, teaching.prediction, np.abs(first), teaching.skipped))
    return out, plant.throws


def test_sigma_covers_the_correction_across_a_change_of_regime_and_no_trial_is_skipped_wrongly():
    taught, throws = teach_the_floor()
    later = taught[3:]
    covered = [np.all(np.abs(p.mean - two_sided_field(g)) <= 2 * p.std + 0.25 * PLACE_TOL) for g, p, _, _ in later]
    skipped = [first for _, _, first, skip in later if skip]
    assert np.mean(covered) >= 0.8, f"2σ covers the true correction at {np.mean(covered):.0%} of the goals"
    assert len(skipped) >= 8 and all(np.all(first <= PLACE_TOL) for first in skipped)  # every goal without a trial lands
    first_on = [np.all(first <= PLACE_TOL) for _, _, first, _ in later]
    assert np.mean(first_on) >= 0.65  # the first throw lands within the placing tolerance at most goals (not in the rise)
    assert throws <= 0.6 * 3 * len(taught)  # the paper's learning: a miss, a hit and its confirmation per goal
    # right of the arm the first goal cannot be predicted from the left, and σ says so
    right = next(k for k, (g, *_) in enumerate(taught) if g[0] > 0)
    g, p, _, _ = taught[right]
    assert np.any(np.abs(p.mean - two_sided_field(g)) > 5 * PLACE_TOL) and p.ratio(PLACE) > 4


def test_the_shared_gp_is_overconfident_on_the_same_cell():
    """The contrast that gives the test above its teeth: the previous default misses the coverage."""
    taught, _ = teach_the_floor(model=CorrectionModel(TeachOptions().learn.tolerance))
    later = taught[3:]
    covered = [np.all(np.abs(p.mean - two_sided_field(g)) <= 2 * p.std + 0.25 * PLACE_TOL) for g, p, _, _ in later]
    assert np.mean(covered) < 0.8
    assert any(skip and not np.all(first <= PLACE_TOL) for _, _, first, skip in later)  # and skips goals it misses


def test_a_lone_goal_far_from_the_others_stands_at_the_fits_own_sigma():
    model = LocalLinearModel(TargetTolerance())
    for g in floor_goals()[:8]:
        model.add(g + two_sided_field(g), g, np.full(4, 1e-4), goal=g)
    model.fit()
    near, far = model.predict(floor_goals()[8]), model.predict(np.array([1.2, -0.992, np.pi, -5.3]))
    assert near.within(PLACE) and not far.within(PLACE)
    assert np.all(far.std > 10 * near.std)

"""Virtual-goal learning (eqs 26–27): the algorithm on plants with known maps, then on the PyBullet plant."""

from __future__ import annotations

import numpy as np
import pytest

from cell.learn import GoalError, LearnOptions, Observation, StopReason, TargetTolerance, learn

from conftest import PAPER_GOAL, hand_model
from fakes import BIAS, AffinePlant, fake_plan

TOL = TargetTolerance()


def test_an_additive_gap_is_learned_in_one_step_and_confirmed():
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(PAPER_GOAL, BIAS), fake_plan)
    assert run.converged and run.trials_to_tolerance == 2 and len(run.trials) == 3
    np.testing.assert_allclose(run.trials[1].virtual_goal, PAPER_GOAL - BIAS)  # ẑ² = ẑ¹ + K e¹
    assert run.trials[2].note == "confirming"
    np.testing.assert_allclose(run.trials[2].virtual_goal, run.trials[1].virtual_goal)  # e² = 0: nothing to refine


def test_a_weaker_plant_is_learned_geometrically():
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(PAPER_GOAL, BIAS, slope=0.5), fake_plan, LearnOptions(max_trials=20))
    ratios = [t.error_measured.ratio(TOL) for t in run.trials]
    assert run.converged
    # with K = I each step keeps 1 − 0.5 of the error
    np.testing.assert_allclose(ratios[1:run.trials_to_tolerance], np.array(ratios[: run.trials_to_tolerance - 1]) * 0.5, rtol=1e-9)


def test_an_overshooting_plant_halves_the_gain():
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(PAPER_GOAL, BIAS, slope=2.5), fake_plan, LearnOptions(max_trials=20))
    assert run.converged
    assert any("gain halved" in t.note for t in run.trials)


def test_the_goal_itself_out_of_reach_ends_the_run():
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(PAPER_GOAL, BIAS), lambda m, z: fake_plan(m, z, False))
    assert run.stop is StopReason.CANNOT_PLAN and len(run.trials) == 1 and run.reason.startswith("cannot plan the goal")


def test_a_lost_measurement_ends_the_run():
    def blind(plan, trial):
        return Observation(False, np.full(4, np.nan), np.full(4, np.nan), None, "held", reason="no frames")

    run = learn(hand_model(), PAPER_GOAL, blind, fake_plan)
    assert run.stop is StopReason.NO_MEASUREMENT and "no measurement (no frames)" in run.reason


def test_the_truth_never_steers_the_learning():
    noise = lambda j: np.array([1e-4, -2e-4, 1e-4, 1e-3]) * np.cos(j)  # noqa: E731
    a = learn(hand_model(), PAPER_GOAL, AffinePlant(PAPER_GOAL, BIAS, noise=noise), fake_plan)
    b = learn(hand_model(), PAPER_GOAL, AffinePlant(PAPER_GOAL, BIAS, noise=noise, truth_offset=0.5), fake_plan)
    assert [t.virtual_goal.tolist() for t in a.trials] == [t.virtual_goal.tolist() for t in b.trials]


def test_orientation_errors_are_wrapped():
    e = GoalError.between(PAPER_GOAL, PAPER_GOAL + [0, 0, 2 * np.pi + 1e-3, 0])
    assert e.phi_rad == pytest.approx(1e-3)


# --------------------------------------------------------------------------- on the PyBullet plant


def learn_on_plant(cell, goal, seed=0, trials=8):
    from cell.run.sim_thrower import SimThrower
    from cell.sim.plant import Plant

    model, spec, body = cell.model, cell.spec, cell.body
    with Plant(spec, body) as plant:
        # run past convergence to see that the true error stays on target
        return learn(model, goal, SimThrower(plant, model, seed), options=LearnOptions(max_trials=trials, confirm_trials=3))


def true_trials_to_tolerance(run) -> int | None:
    """The first trial from which every true error is on target to the end of the run."""
    on = [t.error_true is not None and t.error_true.within(TOL) for t in run.trials]
    if not on[-1]:
        return None
    k = len(on)
    while k > 1 and on[k - 2]:
        k -= 1
    return k


@pytest.mark.slow
def test_learning_converges_on_the_paper_goal(paper_cell):
    run = learn_on_plant(paper_cell, PAPER_GOAL)
    first = run.trials[0].error_true
    assert first.position_m >= 5e-3 or first.phi_rad >= np.radians(0.5)  # the plant really differs
    assert run.converged, run.reason
    assert true_trials_to_tolerance(run) <= 5
    assert all(t.observation.grasp == "held" for t in run.trials)


@pytest.mark.slow
def test_learning_converges_on_a_seeded_suite_of_reachable_goals(paper_cell):
    from cell.learn.suite import reachable_goals

    model = paper_cell.model
    goals = reachable_goals(model, 10, seed=0)
    needed = []
    for goal in goals:
        run = learn_on_plant(paper_cell, goal, trials=7)
        first = run.trials[0].error_true
        assert first.position_m >= 5e-3 or first.phi_rad >= np.radians(0.5), goal
        assert run.converged, (goal, run.reason)
        needed.append(true_trials_to_tolerance(run))
    assert all(n is not None and n <= 5 for n in needed), needed

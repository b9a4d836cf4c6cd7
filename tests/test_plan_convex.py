"""The convex phase-plane planner: global optimum, certificate, dense feasibility, reasons, windows."""

import dataclasses
import re

import numpy as np
import pytest

from cell.model import TorqueSpeedCurve, flight_map, throw_constraints
from cell.plan import METHODS, ConvexOptions, PlanFailure, PlanStatus, SQPOptions, plan, plan_convex, plan_sqp, ydot_windows
from cell.plan.certificate import release_bound
from cell.plan.phase_plane import PhasePlaneOptions, solve_phase_plane
from conftest import PAPER_GOAL, hand_model
from truth import independent_slacks

# releases in the arm's box: the paper's goal and three more (a flick at −57°, a lob, a fast low throw)
GOALS = [PAPER_GOAL] + [
    flight_map(u, hand_model().d, 9.81)
    for u in ([-1.0, 8.0, 0.25, 0.3], [0.3, 5.0, 0.25, 0.3], [0.2, 11.0, 0.28, 0.15])
]


@pytest.fixture(scope="module")
def plans():
    model = hand_model()
    return model, [(g, plan_convex(model, g)) for g in GOALS]


@pytest.mark.slow
def test_convex_optimum_is_never_below_the_best_sqp_start_and_within_its_certificate(plans):
    model, results = plans
    for goal, convex in results:
        sqp = plan_sqp(model, goal, SQPOptions(starts=12, seed=4))
        assert convex.feasible and sqp.feasible
        assert convex.objective >= sqp.objective - 1e-4
        smallest = min(convex.margins_normalised.values())
        cert = convex.certificate
        assert smallest <= cert.upper_bound + 1e-9 and cert.gap == pytest.approx(cert.upper_bound - smallest, abs=1e-12)
        # no motion (SQP's included) beats the release-instant bound
        assert min(sqp.margins_normalised.values()) <= cert.upper_bound + 1e-9


@pytest.mark.slow
def test_paper_goal_is_certified_optimal(plans):
    _, results = plans
    convex = results[0][1]
    assert convex.method == "convex" and convex.certificate.gap < 1e-3
    assert abs(convex.release.theta - 0.346) < 0.03 and abs(convex.release.theta_dot - 9.28) < 0.15
    search = convex.start_search
    assert len(search.theta) >= 7 and list(search.theta) == sorted(search.theta)
    assert min(search.theta) < convex.start_theta < max(search.theta)


@pytest.mark.slow
def test_convex_plans_satisfy_every_constraint_densely(plans):
    model, results = plans
    for _, plan in results:
        t = np.linspace(0, plan.trajectory.duration, 3001)
        th, w, a = plan.trajectory.evaluate(t)
        for name, value in independent_slacks(model, plan.release.radius, t, th, w, a).items():
            assert value.min() > 0, name
        assert plan.trajectory.evaluate([0.0])[1][0] == pytest.approx(0.0, abs=1e-9)


def test_certificate_is_the_best_single_instant():
    model = hand_model()
    u = [r for r in model.releases(PAPER_GOAL) if r.feasible][0].u
    cons = throw_constraints(model, u[2])
    cert = release_bound(cons, u[0], u[1])
    # brute force over the release acceleration
    a = np.linspace(-2000, 2000, 400001)
    slacks = cons.slacks(u[0], u[1], a, rows=cons.forward_rows)
    assert cert.upper_bound == pytest.approx(slacks.min(axis=1).max(), abs=1e-6)


def test_more_cells_and_rounds_do_not_change_the_optimum():
    model = hand_model()
    u = [r for r in model.releases(PAPER_GOAL) if r.feasible][0].u
    coarse = solve_phase_plane(model, u, -0.3, PhasePlaneOptions(cells=100))
    fine = solve_phase_plane(model, u, -0.3, PhasePlaneOptions(cells=200, rounds=10, round_tol=1e-10))
    assert coarse.ok and fine.ok
    assert fine.objective == pytest.approx(coarse.objective, abs=2e-5)
    # exact for piecewise-constant acceleration: the node times add up to the flight of b
    assert 0 < coarse.duration <= 1.0


@pytest.mark.slow
def test_a_goal_the_arm_is_too_weak_for_names_the_limit():
    # 1 N·m instead of 18: at the paper's release no acceleration keeps the block from rolling
    model = hand_model()
    weak = dataclasses.replace(model, arm=dataclasses.replace(model.arm, torque_curve=TorqueSpeedCurve((0.0, 4 * np.pi), (1.0, 0.7))))
    plan = plan_convex(weak, PAPER_GOAL)
    assert plan.status is PlanStatus.INFEASIBLE
    assert "M_A<0" in plan.reason and "tau<=xi[0]+" in plan.reason and "short by" in plan.reason
    assert plan.certificate.upper_bound < 0
    assert not plan_sqp(weak, PAPER_GOAL, SQPOptions(starts=4)).feasible


@pytest.mark.slow
def test_a_windup_beats_every_monotone_motion():
    # release at −57° and 8 rad/s: from rest below, the block would tip; swinging back first works
    model = hand_model()
    goal = GOALS[1]
    monotone = plan_convex(model, goal, ConvexOptions(windup=False))
    windup = plan_convex(model, goal)
    assert windup.feasible and windup.samples.theta_dot.min() < -1.0  # it really swings back
    assert windup.objective > monotone.objective + 0.1


@pytest.mark.parametrize("method", METHODS)
def test_an_unreachable_goal_is_out_of_reach_by_the_flight_alone(method):
    """Either planner: no release within the arm's box reaches (2 m, 0, 120°, −4 m/s). The reason names the speed the
    closest release needs, which the flight inverse confirms, against θ̇_max = 720°/s."""
    model, goal = hand_model(), [2.0, 0.0, np.radians(120), -4.0]
    result = plan(model, goal, method=method)
    assert result.status is PlanStatus.INFEASIBLE and result.failure is PlanFailure.OUT_OF_REACH and result.trajectory is None
    m = re.search(r"release speed ([0-9.]+) rad/s exceeds θ̇_max 12.57 rad/s", result.reason)
    assert m, result.reason
    roots = model.releases(goal)
    assert roots and not any(r.feasible for r in roots)
    assert min(abs(r.u[1] - float(m.group(1))) for r in roots) < 0.005 and float(m.group(1)) > 4 * np.pi


@pytest.mark.slow
def test_deterministic():
    model = hand_model()
    a, b = plan_convex(model, GOALS[2]), plan_convex(model, GOALS[2])
    np.testing.assert_array_equal(a.trajectory.ctrl, b.trajectory.ctrl)
    assert a.objective == b.objective and a.start_search == b.start_search


@pytest.mark.slow
def test_ydot_window_of_the_papers_goal():
    model = hand_model()
    w = ydot_windows(model, 0.0, 0.4, np.radians(150), step=0.25)
    assert len(w.windows) == 1
    lo, hi = w.windows[0]
    assert lo < 0.0 < hi  # the paper throws there at the apex
    # inside the window a plan exists, just outside none does
    assert plan_convex(model, [0.0, 0.4, np.radians(150), 0.5 * (lo + hi)]).feasible
    assert not plan_convex(model, [0.0, 0.4, np.radians(150), hi + 0.01]).feasible
    assert not plan_convex(model, [0.0, 0.4, np.radians(150), lo - 0.01]).feasible
    assert w.window_margins[0] > 0
    # the edges, bisected on the sign alone (feasible_at), are where the full margin (wind-ups included) changes sign
    from cell.plan.windows import margin_at

    for inside, outside in ((lo, lo - 2e-3), (hi, hi + 2e-3)):
        assert margin_at(model, 0.0, 0.4, np.radians(150), inside, ConvexOptions()) > 0
        assert margin_at(model, 0.0, 0.4, np.radians(150), outside, ConvexOptions()) <= 0

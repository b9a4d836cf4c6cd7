"""The paper's SQP planner: gradients, the paper's goal, dense feasibility, infeasibility."""

import dataclasses
import re

import numpy as np
import pytest

from cell.model import TorqueSpeedCurve, flight_map, wrap_angle
from cell.plan import NLPOptions, PlanFailure, PlanStatus, SQPOptions, ThrowNLP, plan_sqp
from conftest import PAPER_GOAL
from truth import independent_slacks


def _fd_jacobian(f, x, h=1e-7):
    return np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(x.size)])


@pytest.mark.parametrize("objective", ["maxmin", "paper"])
def test_analytic_gradients_match_finite_differences(model, objective):
    root = [r for r in model.releases(PAPER_GOAL) if r.feasible][0]
    nlp = ThrowNLP(model, root.u, NLPOptions(objective=objective), extra_tau=[0.37, 4.5])
    rng = np.random.default_rng(0)
    for _ in range(3):
        x = nlp.random_start(rng) + rng.normal(0, 1e-3, nlp.size)
        np.testing.assert_allclose(nlp.ineq_jac(x), _fd_jacobian(nlp.ineq, x), rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(nlp.eq_jac(x), _fd_jacobian(nlp.eq, x), atol=1e-8)
        g = nlp.objective(x)[1]
        np.testing.assert_allclose(g, _fd_jacobian(lambda y: np.array([nlp.objective(y)[0]]), x)[0], atol=1e-7)


@pytest.fixture(scope="module")
def sqp_plan():
    from conftest import hand_model

    model = hand_model()
    return model, plan_sqp(model, PAPER_GOAL, SQPOptions(starts=8, seed=1))


@pytest.mark.slow
def test_paper_goal_is_planned_feasibly(sqp_plan):
    model, plan = sqp_plan
    assert plan.status is PlanStatus.OPTIMAL and plan.feasible
    rel = plan.release
    assert rel.theta == pytest.approx(0.346, abs=0.03)
    assert rel.theta_dot == pytest.approx(9.28, abs=0.15)
    # The spline's own end state reproduces the goal through the flight model.
    th, w, _ = plan.trajectory.evaluate([plan.trajectory.duration])
    z = flight_map([th[0], w[0], rel.radius, rel.flight_time], model.d, model.gravity)
    err = z - PAPER_GOAL
    err[2] = wrap_angle(err[2])
    assert np.max(np.abs(err)) < 1e-6
    # Starts at rest.
    assert plan.trajectory.evaluate([0.0])[1][0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.slow
def test_dense_samples_satisfy_every_constraint_by_independent_formulas(sqp_plan):
    model, plan = sqp_plan
    s = plan.samples
    assert s.t.size >= 200 and s.t[0] == 0 and s.t[-1] == pytest.approx(plan.release.time)
    # an even finer grid than the reported one, recomputed from the spline
    t = np.linspace(0, plan.trajectory.duration, 2001)
    th, w, a = plan.trajectory.evaluate(t)
    slacks = independent_slacks(model, plan.release.radius, t, th, w, a)
    for name, value in slacks.items():
        assert value.min() > 0, name
        # the reported margin is the dense minimum, in physical units
        assert plan.margins[name] == pytest.approx(value.min(), rel=2e-3, abs=1e-6), name
    # the reported samples are the model's own values
    ref = independent_slacks(model, plan.release.radius, s.t, s.theta, s.theta_dot, s.theta_ddot)
    np.testing.assert_allclose(-s.M_A, ref["M_A"], atol=1e-12)
    # and the part rests stably at the start angle
    rest = independent_slacks(model, plan.release.radius, 0, plan.start_theta, 0.0, 0.0)
    assert min(rest["N"], rest["M_A"], rest["M_B"]) > 0


@pytest.mark.slow
def test_knots_alone_are_not_enough_but_refinement_fixes_it(model):
    # The paper's knots-only NLP: some local optima violate constraints between knots.
    knots_only = plan_sqp(model, PAPER_GOAL, SQPOptions(starts=12, seed=3, refine_rounds=0))
    refined = plan_sqp(model, PAPER_GOAL, SQPOptions(starts=12, seed=3))
    assert refined.feasible
    assert refined.stats.feasible >= knots_only.stats.feasible
    for rec in refined.stats.records:
        assert not rec.feasible or rec.objective <= refined.objective + 1e-12


@pytest.mark.slow
def test_a_goal_the_arm_cannot_throw_is_infeasible_with_the_constraint_named(model):
    """1 N·m instead of 18: flights reach the paper's goal, no motion does. The reason names the constraint the best
    start breaks, by how much and when, and the motion really breaks it there (by the paper's formulas again)."""
    weak = dataclasses.replace(model, arm=dataclasses.replace(model.arm, torque_curve=TorqueSpeedCurve((0.0, 4 * np.pi), (1.0, 0.7))))
    plan = plan_sqp(weak, PAPER_GOAL, SQPOptions(starts=4))
    assert plan.status is PlanStatus.INFEASIBLE and plan.failure is PlanFailure.NO_FEASIBLE_MOTION
    m = re.fullmatch(r"no motion keeps every constraint: best of 4 starts has (\S+): violated by ([0-9.]+) N·m at t = ([0-9.]+) s",
                     plan.reason)
    assert m, plan.reason
    name, by, at = m.group(1), float(m.group(2)), float(m.group(3))
    worst = min(plan.violated, key=lambda r: r.normalised)
    assert worst.name == name and worst.group == "tau"
    t = np.linspace(0, plan.trajectory.duration, 4001)
    th, w, a = plan.trajectory.evaluate(t)
    tau = independent_slacks(weak, plan.release.radius, t, th, w, a)["tau"]
    assert tau.min() == pytest.approx(-by, abs=2e-3) and t[np.argmin(tau)] == pytest.approx(at, abs=2e-3)


@pytest.mark.slow
def test_same_seed_same_plan(model):
    a = plan_sqp(model, PAPER_GOAL, SQPOptions(starts=3, seed=9))
    b = plan_sqp(model, PAPER_GOAL, SQPOptions(starts=3, seed=9))
    np.testing.assert_array_equal(a.trajectory.ctrl, b.trajectory.ctrl)
    assert a.objective == b.objective


@pytest.mark.slow
def test_maxmin_is_consistent_across_starts_and_never_below_the_paper_objective(model):
    paper = plan_sqp(model, PAPER_GOAL, SQPOptions(nlp=NLPOptions(objective="paper"), starts=8, seed=2))
    maxmin = plan_sqp(model, PAPER_GOAL, SQPOptions(starts=8, seed=2))
    assert paper.feasible and maxmin.feasible
    # every converged max–min start lands on the same optimum
    same = [r.objective for r in maxmin.stats.records if r.feasible]
    assert len(same) >= 6 and max(same) - min(same) < 1e-3
    # and its smallest margin is the best either objective reaches
    assert min(maxmin.margins_normalised.values()) >= min(paper.margins_normalised.values()) - 1e-9
    # eq (22) is defined over margins >= 0: a violated margin earns nothing
    nlp = ThrowNLP(model, [r for r in model.releases(PAPER_GOAL) if r.feasible][0].u, NLPOptions(objective="paper"))
    assert nlp.objective_value([-3.0, 1, 1, 1, 1, 1]) == pytest.approx(2.5)

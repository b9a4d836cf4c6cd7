"""Rest-to-rest motions (the production cell's carry and return): exact rests, every row kept, time-optimal.

The planner is an LP over the phase plane (:mod:`cell.plan.rest_to_rest`). Its truth here is independent of
it: for a pure-inertia arm the closed-form bang-bang (or trapezoid, at the speed limit) time; for the paper's
arm and part, the classical numerical integration of the time-optimal profile (Bobrow; Shin & McKay): from
rest at the start with the largest acceleration the rows allow, backward from rest at the end with the
largest deceleration, both under the largest speed the rows allow at each angle, on a grid 20× finer than the
LP's — the fastest motion there is, so the LP may not beat it and should come within a percent of it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cell.model import ArmModel, TorqueSpeedCurve
from cell.model.constraints import arm_constraints, carry_constraints
from cell.model.forms import A, B, COS, ONE, SIN, TH, W
from cell.plan.rest_to_rest import RestToRestOptions, dense_samples, plan_carry, plan_return

FINE = 4000


@pytest.fixture(scope="module")
def paper_model(paper_cell):
    return paper_cell.model


def _interval(C: np.ndarray, floors: np.ndarray, theta: float, b: float, direction: int) -> tuple[float, float]:
    """The accelerations a every row allows at (θ, b = θ̇²) for a motion in ``direction``: [lo, hi] (lo > hi: none)."""
    w = direction * math.sqrt(max(b, 0.0))
    rest = C[:, B] * b + C[:, W] * w + C[:, COS] * math.cos(theta) + C[:, SIN] * math.sin(theta) + C[:, TH] * theta + C[:, ONE]
    need = floors - rest  # C_A a ≥ need
    ca = C[:, A]
    if np.any((ca == 0) & (need > 1e-12)):
        return np.inf, -np.inf
    up, down = ca > 0, ca < 0
    lo = np.max(need[up] / ca[up]) if up.any() else -np.inf
    hi = np.min(need[down] / ca[down]) if down.any() else np.inf
    return float(lo), float(hi)


def fastest_time(cons, floors, theta_a: float, theta_b: float) -> float:
    """The time-optimal rest-to-rest time by integrating the extremal accelerations (independent of the LP)."""
    direction = 1 if theta_b > theta_a else -1
    rows = np.flatnonzero(cons.speed_side * direction >= 0)
    C, fl = cons.coeffs[rows], floors[rows]
    theta = np.linspace(theta_a, theta_b, FINE + 1)
    ds = abs(theta_b - theta_a) / FINE  # s = |θ − θ_a|; d(b)/ds = 2 s̈ = 2 direction θ̈

    def allowed(th, b):
        lo, hi = _interval(C, fl, th, b, direction)
        return (lo, hi) if direction > 0 else (-hi, -lo)  # in s: s̈ = direction θ̈

    def speed_cap(th):  # the largest b with a non-empty interval (bisection)
        lo, hi = 0.0, 400.0
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            a_lo, a_hi = allowed(th, mid)
            lo, hi = (mid, hi) if a_lo <= a_hi else (lo, mid)
        return lo

    cap = np.array([speed_cap(th) for th in theta[:: FINE // 200]])
    cap = np.interp(theta, theta[:: FINE // 200], cap)
    fwd = np.zeros(FINE + 1)
    for k in range(FINE):
        fwd[k + 1] = min(max(fwd[k] + 2 * allowed(theta[k], fwd[k])[1] * ds, 0.0), cap[k + 1])
    bwd = np.zeros(FINE + 1)
    for k in range(FINE, 0, -1):
        bwd[k - 1] = min(max(bwd[k] - 2 * allowed(theta[k], bwd[k])[0] * ds, 0.0), cap[k - 1])
    b = np.minimum(fwd, bwd)
    w = np.sqrt(b)
    return float(np.sum(2 * ds / np.maximum(w[:-1] + w[1:], 1e-12)))


def _check_motion(motion, cons, theta_a, theta_b):
    """Rests exact at both ends; every row ≥ 0 and ≥ its floor (to 1e-3) on the dense grid."""
    assert motion.feasible, motion.reason
    th, w, a = motion.evaluate(np.array([0.0, motion.duration]))
    assert th[0] == pytest.approx(theta_a, abs=1e-12) and th[1] == pytest.approx(theta_b, abs=1e-12)
    assert w[0] == 0.0 and w[1] == 0.0
    t, theta, theta_dot, theta_ddot = dense_samples(motion)
    assert theta_dot[0] == pytest.approx(0.0, abs=1e-12) and abs(theta_dot[-1]) < 1e-6
    kept = np.isfinite(motion.floors)
    slacks = cons.slacks(theta, theta_dot, theta_ddot)[:, kept]
    assert slacks.min() >= 0.0
    assert np.all(slacks.min(axis=0) >= motion.floors[kept] - 1e-3)
    # the motion is monotone and stays between its ends
    assert np.all(np.diff(theta) * np.sign(theta_b - theta_a) >= -1e-12)


def test_a_pure_inertia_arm_moves_bang_bang_or_at_its_speed_limit():
    J, tau, w_max, h = 0.05, 10.0, 12.0, 0.1
    arm = ArmModel(J, 0.0, 0.0, -math.pi / 2, math.pi / 2, w_max, TorqueSpeedCurve((0.0, w_max), (tau, tau)), 0.0,
                   0.1, 0.3, 0.004, 0.002)
    for dtheta in (0.3, 2.5):  # peak speed √(Δθ τ_e / J): 7.3 rad/s (bang-bang), 21 rad/s > 12 (a cruise between)
        motion = plan_return(arm, 9.81, -dtheta / 2, dtheta / 2, RestToRestOptions(torque_headroom=h))
        _check_motion(motion, arm_constraints(arm, 9.81), -dtheta / 2, dtheta / 2)
        acc = (1 - h) * tau / J
        peak = math.sqrt(dtheta * acc)
        exact = 2 * dtheta / peak if peak <= w_max else dtheta / w_max + w_max / acc
        assert exact * (1 - 1e-6) <= motion.duration <= 1.01 * exact, (dtheta, motion.duration, exact)


@pytest.mark.parametrize("theta_a, theta_b", [(0.45, -math.pi / 6), (-math.pi / 6, 1.2)])
def test_the_empty_return_is_as_fast_as_the_arm_allows(paper_model, theta_a, theta_b):
    arm = paper_model.arm
    motion = plan_return(arm, paper_model.gravity, theta_a, theta_b)
    cons = arm_constraints(arm, paper_model.gravity)
    _check_motion(motion, cons, theta_a, theta_b)
    best = fastest_time(cons, motion.floors, theta_a, theta_b)
    assert best * (1 - 2e-3) <= motion.duration <= best * 1.01, (motion.duration, best)


@pytest.mark.parametrize("theta_a, theta_b", [(-math.pi / 6, -0.02), (-math.pi / 6, -0.6)])
def test_the_carry_keeps_the_grasp_and_is_as_fast_as_it_allows(paper_model, theta_a, theta_b):
    radius = 0.28
    motion = plan_carry(paper_model, radius, theta_a, theta_b)
    cons = carry_constraints(paper_model, radius)
    _check_motion(motion, cons, theta_a, theta_b)
    grasp = cons.grasp_rows
    assert np.all(motion.floors[grasp] > 0)  # the grasp kept with a margin, not merely ≥ 0 (friction too, above −50°)
    best = fastest_time(cons, motion.floors, theta_a, theta_b)
    assert best * (1 - 2e-3) <= motion.duration <= best * 1.02, (motion.duration, best)


def test_below_where_friction_holds_the_part_rests_on_the_outer_stopper(paper_model):
    # μ = 1.2: below θ = −atan(1.2) ≈ −50° the plate's friction cannot hold the block at rest; the carry there
    # keeps every other row (the stopper holds it, as in the paper's model) and drops only the friction's
    cons = carry_constraints(paper_model, 0.28)
    motion = plan_carry(paper_model, 0.28, -math.pi / 6, -0.95)
    _check_motion(motion, cons, -math.pi / 6, -0.95)
    dropped = [n for n, f in zip(cons.names, motion.floors) if not np.isfinite(f)]
    assert dropped == ["slip"]
    assert plan_carry(paper_model, 0.28, -math.pi / 6, -0.6).floors[cons.names.index("slip")] > 0


def test_a_part_that_cannot_rest_on_the_way_has_no_carry(paper_model):
    # the block tips about A resting below θ ≈ −63° (cos θ + (e / l_A) sin θ < 0)
    motion = plan_carry(paper_model, 0.28, -math.pi / 6, -1.3)
    assert not motion.feasible and "rest" in motion.reason

"""The fast flight inverse against the one it replaced (``flight_reference.py``): the same roots, order and reasons.

Goals come from seeded random releases in seeded random boxes, plus the cases where the scan is delicate: goals
whose branches fold into each other (the quadratic's discriminant vanishing) inside the searched flight times,
x = 0 (the paper's goal), ẏ at or next to 0, a release speed crossing 0 on the grid, and goals out of reach.
"""

import numpy as np
import pytest

import flight_reference
from cell.model import flight_map
from cell.model.flight import FlightBox, _flight_inverse, goal_residual


def _box(rng) -> FlightBox:
    theta = rng.uniform(0.8, 1.7)
    r_min = rng.uniform(0.03, 0.15)
    return FlightBox(-theta, theta, rng.uniform(6.0, 16.0), r_min, r_min + rng.uniform(0.05, 0.3),
                     rng.choice([1.0, 2.0, 2.5]))


def _fold_goal(rng, gravity, t_max):
    """A goal whose quadratic has a double root at a flight time t* inside (0, t_max]: the branches meet there."""
    t_star = rng.uniform(0.05, t_max)
    x, ydot = rng.choice([-1.0, 1.0]) * rng.uniform(0.0, 0.5), rng.uniform(-3.0, 2.0)
    if abs(ydot + gravity * t_star) < 1e-3:
        ydot += 0.1
    py = -x * x / (4.0 * t_star * (ydot + gravity * t_star))  # x² − 4 T p_y · (−(ẏ + gT)) = 0 at T = t*
    y = py + ydot * t_star + 0.5 * gravity * t_star**2
    return np.array([x, y, rng.uniform(-np.pi, np.pi), ydot])


def _cases(n=120, seed=2026):
    rng = np.random.default_rng(seed)
    gravity = 9.81
    for i in range(n):
        box, d = _box(rng), rng.uniform(0.0, 0.04)
        kind = i % 6
        if kind == 0:  # a release inside the box
            u = np.array([rng.uniform(box.theta_min, box.theta_max), rng.uniform(0.3, box.theta_dot_max),
                          rng.uniform(box.radius_min, box.radius_max), rng.uniform(0.03, box.flight_time_max)])
            goal = flight_map(u, d, gravity)
        elif kind == 1:
            goal = _fold_goal(rng, gravity, box.flight_time_max)
        elif kind == 2:  # x = 0, ẏ = 0 or next to it (the paper's kind of goal)
            goal = np.array([0.0, rng.uniform(0.1, 0.6), rng.uniform(-np.pi, np.pi), rng.choice([0.0, 1e-12, -1e-9])])
        elif kind == 3:  # ẏ = −g t on a sample of the grid: the regular branch's speed crosses 0 there
            t = box.flight_time_max * rng.integers(1, 4000) / 4000
            goal = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.2, 0.5), rng.uniform(-np.pi, np.pi), -gravity * t])
        elif kind == 4:  # far away, or behind the arm: few roots, all of them out of the box
            goal = np.array([rng.uniform(-3.0, 3.0), rng.uniform(-1.0, 3.0), rng.uniform(-np.pi, np.pi),
                             rng.uniform(-8.0, 8.0)])
        else:  # a fast, many-revolution release
            u = np.array([rng.uniform(-1.0, 1.0), rng.uniform(1.5, 3.5) * box.theta_dot_max,
                          rng.uniform(box.radius_min, box.radius_max), rng.uniform(0.5, box.flight_time_max)])
            goal = flight_map(u, d, gravity)
        yield goal, d, gravity, box


@pytest.mark.parametrize("feasible_only", [False, True])
def test_fast_inverse_finds_the_reference_roots_in_its_order(feasible_only):
    found = 0
    for goal, d, gravity, box in _cases():
        old = flight_reference._flight_inverse(goal, d, gravity, box, feasible_only=feasible_only)
        new = _flight_inverse(goal, d, gravity, box, feasible_only=feasible_only)
        assert len(new) == len(old), (goal, d, box)
        for a, b in zip(old, new):
            np.testing.assert_allclose(b.u, a.u, rtol=0, atol=1e-10, err_msg=str((goal, d, box)))
            assert (b.revolutions, b.violations) == (a.revolutions, a.violations)
            assert np.max(np.abs(goal_residual(b.u, goal, d, gravity))) < 1e-9  # a true root, not only the old one
        found += len(new)
    assert found > (20 if feasible_only else 500)  # the cases do have roots to compare

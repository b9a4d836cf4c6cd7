"""Ballistic flight: the forward map, its Jacobian and the all-roots inverse."""

import numpy as np
import pytest

from cell.model import flight_inverse, flight_map, flight_jacobian, flight_states, wrap_angle
from conftest import PAPER_GOAL


@pytest.mark.slow
def test_random_releases_are_recovered_by_the_inverse(model):
    rng = np.random.default_rng(7)
    box = model.box
    for _ in range(150):
        u = np.array([rng.uniform(-1.5, 1.5), rng.uniform(0.5, 12.5), rng.uniform(0.1, 0.3), rng.uniform(0.03, 1.9)])
        z = flight_map(u, model.d, model.gravity)
        roots = flight_inverse(z, model.d, model.gravity, box)
        assert any(np.allclose(r.u, u, rtol=0, atol=1e-8) for r in roots), (u, [r.u for r in roots])
        for r in roots:  # every root is a true solution
            res = flight_map(r.u, model.d, model.gravity) - z
            res[2] = wrap_angle(res[2])
            assert np.max(np.abs(res)) < 1e-9


def test_paper_goal_inverts_near_the_reported_release(model):
    roots = [r for r in model.releases(PAPER_GOAL) if r.feasible]
    assert len(roots) == 1
    theta_t, theta_dot_t, radius, t_f = roots[0].u
    # The paper reports (0.346 rad, 9.28 rad/s); its numbers agree with the model to ~1 %.
    assert theta_t == pytest.approx(0.346, abs=0.005)
    assert theta_dot_t == pytest.approx(9.28, rel=0.015)
    assert radius == pytest.approx(0.28, abs=0.01)
    assert t_f == pytest.approx(0.245, abs=0.005)
    assert model.d == pytest.approx(0.019)


def test_extra_revolutions_give_several_roots(model):
    # A high, slow goal: the part can turn once more on a faster, shorter-radius throw.
    u0 = np.array([0.2, 6.0, 0.25, 0.5])
    z = flight_map(u0, model.d, model.gravity)
    roots = flight_inverse(z, model.d, model.gravity, model.box)
    assert len({r.revolutions for r in roots}) >= 2
    assert any(r.revolutions == 0 and np.allclose(r.u, u0, atol=1e-8) for r in roots)


def test_jacobian_matches_finite_differences(model):
    rng = np.random.default_rng(3)
    for _ in range(20):
        u = np.array([rng.uniform(-1.5, 1.5), rng.uniform(0.5, 12.5), rng.uniform(0.1, 0.3), rng.uniform(0.03, 1.9)])
        J = flight_jacobian(u, model.d, model.gravity)
        h = 1e-6
        J_fd = np.column_stack(
            [
                (flight_map(u + h * e, model.d, model.gravity) - flight_map(u - h * e, model.d, model.gravity)) / (2 * h)
                for e in np.eye(4)
            ]
        )
        np.testing.assert_allclose(J, J_fd, rtol=1e-6, atol=1e-7)


def test_flight_is_the_closed_form_parabola_of_a_point_on_the_arm(model):
    theta_t, w, r = 0.3, 8.0, 0.25
    d = model.d
    # release position and velocity from the arm's rigid rotation, by hand
    p0 = np.array([r * np.cos(theta_t) - d * np.sin(theta_t), r * np.sin(theta_t) + d * np.cos(theta_t)])
    v0 = w * np.array([-p0[1], p0[0]])
    t = np.linspace(0, 0.5, 11)
    states = flight_states([theta_t, w, r, 0.5], d, model.gravity, t)
    np.testing.assert_allclose(states[:, 0], p0[0] + v0[0] * t)
    np.testing.assert_allclose(states[:, 1], p0[1] + v0[1] * t - 0.5 * 9.81 * t**2)
    np.testing.assert_allclose(states[:, 2], theta_t + w * t)
    np.testing.assert_allclose(states[:, 4], v0[1] - 9.81 * t)


def test_unreachable_goal_returns_roots_with_reasons(model):
    # Far away: only releases faster than θ̇_max reach it.
    roots = model.releases([2.5, 0.0, np.radians(90), -3.0])
    assert roots and not any(r.feasible for r in roots)
    assert any("exceeds θ̇_max" in v for r in roots for v in r.violations)

"""The dynamic grasp (eqs 1–3), the arm's inverse dynamics (eq 20) and the torque–speed curve."""

import numpy as np
import pytest

from cell.model import TorqueSpeedCurve
from cell.model.grasp import grasp
from conftest import hand_model


def rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def newton_euler(model, radius, theta, w, a):
    """Contact force and moments about A and B by finite differences of the CoM path."""
    part, m, g = model.part, model.part.mass, model.gravity
    h = 1e-5

    def p_G(dt):
        return rot(theta + w * dt + 0.5 * a * dt**2) @ np.array([radius, model.d])

    acc = (p_G(h) - 2 * p_G(0) + p_G(-h)) / h**2
    F_c = m * acc - m * np.array([0.0, -g])  # contact force on the part
    R = rot(theta)
    e_n = R @ np.array([0.0, 1.0])
    N = F_c @ e_n
    plate = model.arm.plate_thickness
    p_A = R @ np.array([radius + part.l_A, plate])
    p_B = R @ np.array([radius - part.l_B, plate])
    M_G = part.inertia * a  # moment of contact forces about the CoM
    return N, M_G + cross(p_G(0) - p_A, F_c), M_G + cross(p_G(0) - p_B, F_c)


@pytest.mark.parametrize("plate", [0.0, 0.004])
def test_grasp_matches_newton_euler(plate):
    model = hand_model(plate_thickness=plate)
    rng = np.random.default_rng(11)
    for _ in range(25):
        r, th, w, a = rng.uniform(0.1, 0.3), rng.uniform(-1.5, 1.5), rng.uniform(-12, 12), rng.uniform(-400, 400)
        N, MA, MB = grasp(model.part, r, model.d, model.gravity, th, w, a)
        N_ref, MA_ref, MB_ref = newton_euler(model, r, th, w, a)
        scale = model.part.mass * (abs(a) * 0.3 + w * w * 0.3 + 9.81)
        assert N[0] == pytest.approx(N_ref, abs=1e-5 * scale)
        assert MA[0] == pytest.approx(MA_ref, abs=1e-6 * scale)
        assert MB[0] == pytest.approx(MB_ref, abs=1e-6 * scale)


def test_grasp_is_the_papers_equations_without_a_plate():
    model = hand_model(plate_thickness=0.0)
    p, g, d = model.part, model.gravity, model.d
    m, J, lA, lB = p.mass, p.inertia, p.l_A, p.l_B
    r, th, w, a = 0.25, 0.4, 7.0, 60.0
    c, s = np.cos(th), np.sin(th)
    N, MA, MB = grasp(p, r, d, g, th, w, a)
    assert N[0] == pytest.approx(m * r * a - m * d * w**2 + m * g * c)  # (1)
    assert MA[0] == pytest.approx(
        J * a - m * lA * r * a + m * d**2 * a + m * lA * d * w**2 + m * d * r * w**2 - m * lA * g * c - m * d * g * s
    )  # (2)
    assert MB[0] == pytest.approx(
        J * a + m * lB * r * a + m * d**2 * a - m * lB * d * w**2 + m * d * r * w**2 + m * lB * g * c - m * d * g * s
    )  # (3)


def test_static_pose_by_hand(model):
    # At rest at 30°: N = m g cos θ; the moments of gravity about the edge ends.
    th = np.radians(30)
    m, g, e = model.part.mass, model.gravity, model.part.height
    N, MA, MB = grasp(model.part, 0.2, model.d, g, th, 0.0, 0.0)
    assert N[0] == pytest.approx(0.029 * 9.81 * np.cos(th))
    assert MA[0] == pytest.approx(-m * g * (0.03 * np.cos(th) + e * np.sin(th)))
    assert MB[0] == pytest.approx(m * g * (0.03 * np.cos(th) - e * np.sin(th)))
    # Tips over B when tan θ > l_B / e (here 63.4°): M_B changes sign there.
    tip = np.arctan(0.03 / e)
    assert grasp(model.part, 0.2, model.d, g, tip - 1e-3, 0, 0)[2][0] > 0
    assert grasp(model.part, 0.2, model.d, g, tip + 1e-3, 0, 0)[2][0] < 0


def test_rolling_comes_from_coasting_not_from_acceleration(model):
    # M_A's θ̈ coefficient is negative beyond r ≈ 2 cm: accelerating presses A down...
    r = 0.25
    coeff = model.grasp_forms(r)[1, 0]
    assert coeff < 0
    # ...while coasting fast at the paper's release lifts B, rolling the block about A.
    _, MA, _ = grasp(model.part, r, model.d, model.gravity, 0.35, 9.3, 0.0)
    assert MA[0] > 0


def test_inverse_dynamics_matches_lagrangian(model):
    rng = np.random.default_rng(5)
    arm, part, g = model.arm, model.part, model.gravity
    for _ in range(10):
        r, th, w, a = rng.uniform(0.1, 0.3), rng.uniform(-1.5, 1.5), rng.uniform(-12, 12), rng.uniform(-300, 300)
        J_R = arm.inertia + part.inertia + part.mass * (r**2 + model.d**2)

        def V(t):  # potential energy of arm and part: g Σ m y
            y_part = (rot(t) @ np.array([r, model.d]))[1]
            y_arm = (rot(t) @ np.array([0.0, arm.first_moment_v / (2700 * 0.62 * 0.15 * 0.006)]))[1]
            return g * (part.mass * y_part + 2700 * 0.62 * 0.15 * 0.006 * y_arm)

        h = 1e-6
        tau_ref = J_R * a + (V(th + h) - V(th - h)) / (2 * h) + arm.viscous_friction * w
        tau = model.quantities(r, th, w, a)["tau"][0]
        assert tau == pytest.approx(tau_ref, rel=1e-7, abs=1e-7)


def test_torque_speed_curve():
    curve = TorqueSpeedCurve((0.0, 6.0, 4 * np.pi), (18.0, 16.0, 12.6))
    w = np.linspace(-4 * np.pi, 4 * np.pi, 101)
    np.testing.assert_allclose(curve(w), np.interp(np.abs(w), curve.speeds, curve.torques), atol=1e-12)
    assert curve.peak == 18.0
    with pytest.raises(ValueError, match="concave"):
        TorqueSpeedCurve((0.0, 6.0, 12.0), (18.0, 10.0, 9.0))
    with pytest.raises(ValueError, match="non-increasing"):
        TorqueSpeedCurve((0.0, 12.0), (18.0, 19.0))

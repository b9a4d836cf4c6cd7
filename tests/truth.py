"""Independent truth for plan checks: the paper's constraints typed out again, not via the model's forms."""

import numpy as np


def independent_slacks(model, radius, t, th, w, a):
    """(4)–(9) typed out again from the paper (with the plate: e = d − plate), not via the model's forms."""
    p, arm, g, d = model.part, model.arm, model.gravity, model.d
    m, J, lA, lB, e = p.mass, p.inertia, p.l_A, p.l_B, p.height
    c, s = np.cos(th), np.sin(th)
    N = m * radius * a - m * d * w**2 + m * g * c
    MA = (J - m * lA * radius + m * e * d) * a + m * (lA * d + e * radius) * w**2 - m * g * (lA * c + e * s)
    MB = (J + m * lB * radius + m * e * d) * a + m * (e * radius - lB * d) * w**2 + m * g * (lB * c - e * s)
    J_R = arm.inertia + J + m * (radius**2 + d**2)
    tau = J_R * a + arm.viscous_friction * w + g * (m * radius * c - (arm.first_moment_v + m * d) * s)
    tau_lim = np.interp(np.abs(w), arm.torque_curve.speeds, arm.torque_curve.torques)
    return {
        "N": N,
        "M_A": -MA,
        "M_B": MB,
        "theta": np.minimum(th - arm.theta_min, arm.theta_max - th),
        "theta_dot": arm.theta_dot_max - np.abs(w),
        "tau": tau_lim - np.abs(tau),
    }

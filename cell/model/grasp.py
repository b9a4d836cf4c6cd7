"""The dynamic grasp: normal force N and rolling moments M_A, M_B (eqs 1–3).

With e the CoM height above the contact surface (the thin plate under the
part raises it by the plate's thickness, so e = d − h_plate), Newton–Euler
for the part moving rigidly with the arm gives

    N   = m r θ̈ − m d θ̇² + m g cos θ                                    (1)
    M_A = (J − m l_A r + m e d) θ̈ + m (l_A d + e r) θ̇² − m g (l_A cos θ + e sin θ)   (2)
    M_B = (J + m l_B r + m e d) θ̈ + m (e r − l_B d) θ̇² + m g (l_B cos θ − e sin θ)   (3)

which are the paper's equations exactly when e = d (no plate). A is the
outer end of the resting edge (u = +l_A), B the inner one; the part keeps
its grasp while N > 0, M_A < 0 and M_B > 0.
"""

from __future__ import annotations

import numpy as np

from .forms import features, form
from .part import RestingGeometry


def grasp_forms(part: RestingGeometry, radius: float, d: float, gravity: float) -> np.ndarray:
    """(3, 7) linear forms of N [N], M_A [N m], M_B [N m] at throwing radius ``radius`` [m].

    ``d`` is the CoM height above the arm's top surface [m].
    """
    m, J, r, g = part.mass, part.inertia, radius, gravity
    e = part.height
    l_A, l_B = part.l_A, part.l_B
    return np.stack(
        [
            form(theta_ddot=m * r, theta_dot_sq=-m * d, cos=m * g),
            form(
                theta_ddot=J - m * l_A * r + m * e * d,
                theta_dot_sq=m * (l_A * d + e * r),
                cos=-m * g * l_A,
                sin=-m * g * e,
            ),
            form(
                theta_ddot=J + m * l_B * r + m * e * d,
                theta_dot_sq=m * (e * r - l_B * d),
                cos=m * g * l_B,
                sin=-m * g * e,
            ),
        ]
    )


def slip_form(part: RestingGeometry, radius: float, d: float, gravity: float, friction: float) -> np.ndarray:
    """(7,) linear form of μN + F [N]: ≥ 0 while the plate's friction holds the part from sliding outward.

    F = m (−r θ̇² − d θ̈ + g sin θ) is the force along the arm (outward positive) that keeps the part
    moving with it; an outward F the inner stopper supplies (the part rests 0.1 mm from it), an inward
    one only the plate's friction can (the outer stopper stands 2 mm away).
    """
    m, r, g, mu = part.mass, radius, gravity, friction
    return form(theta_ddot=m * (mu * r - d), theta_dot_sq=-m * (mu * d + r), cos=mu * m * g, sin=m * g)


def grasp(part: RestingGeometry, radius: float, d: float, gravity: float, theta, theta_dot, theta_ddot):
    """N, M_A, M_B at the given instants, each (n,) float (N, N m, N m)."""
    values = features(theta, theta_dot, theta_ddot) @ grasp_forms(part, radius, d, gravity).T
    return values[:, 0], values[:, 1], values[:, 2]

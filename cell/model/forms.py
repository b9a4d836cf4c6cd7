"""Linear forms over the motion features of one instant.

Every quantity the planners constrain — N, M_A, M_B, the joint torque, the
joint angle and speed — is linear in the features

    f(θ, θ̇, θ̈) = [θ̈, θ̇², θ̇, cos θ, sin θ, θ, 1]

with coefficients that depend only on the part, the arm and the throwing
radius. That is the one contract between the model and both planners: the
SQP evaluates ``coeffs @ f`` at the knots, the convex planner sees it as
linear in (a, b) = (θ̈, θ̇²) at each fixed θ.
"""

from __future__ import annotations

import numpy as np

FEATURES = ("theta_ddot", "theta_dot_sq", "theta_dot", "cos", "sin", "theta", "one")
N_FEATURES = len(FEATURES)
A, B, W, COS, SIN, TH, ONE = range(N_FEATURES)


def features(theta, theta_dot, theta_ddot) -> np.ndarray:
    """(n, 7) features of n instants (inputs broadcast to shape (n,))."""
    theta, theta_dot, theta_ddot = np.broadcast_arrays(
        np.atleast_1d(np.asarray(theta, float)),
        np.atleast_1d(np.asarray(theta_dot, float)),
        np.atleast_1d(np.asarray(theta_ddot, float)),
    )
    return np.stack(
        [theta_ddot, theta_dot**2, theta_dot, np.cos(theta), np.sin(theta), theta, np.ones_like(theta)],
        axis=-1,
    )


def feature_derivatives(theta, theta_dot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """∂f/∂θ, ∂f/∂θ̇, ∂f/∂θ̈, each (n, 7)."""
    theta, theta_dot = np.broadcast_arrays(
        np.atleast_1d(np.asarray(theta, float)), np.atleast_1d(np.asarray(theta_dot, float))
    )
    n = theta.shape[0]
    d_theta = np.zeros((n, N_FEATURES))
    d_theta[:, COS] = -np.sin(theta)
    d_theta[:, SIN] = np.cos(theta)
    d_theta[:, TH] = 1.0
    d_w = np.zeros((n, N_FEATURES))
    d_w[:, B] = 2.0 * theta_dot
    d_w[:, W] = 1.0
    d_a = np.zeros((n, N_FEATURES))
    d_a[:, A] = 1.0
    return d_theta, d_w, d_a


def form(**coefficients: float) -> np.ndarray:
    """A (7,) coefficient row from named features, e.g. ``form(theta_ddot=m*r, cos=m*g)``."""
    row = np.zeros(N_FEATURES)
    for name, value in coefficients.items():
        row[FEATURES.index(name)] = value
    return row

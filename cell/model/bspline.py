"""Uniform cubic B-splines (eq 12) for the joint trajectory.

Segment i (0 ≤ i < n) covers t ∈ [iΔt, (i+1)Δt] with local s ∈ [0, 1] and
uses control points θ̂_{i−1} … θ̂_{i+2}; the n + 3 control points are stored
as ``ctrl[0] = θ̂_{−1}`` … ``ctrl[n+2] = θ̂_{n+1}``. Path derivatives (d/ds)
and time derivatives (d/dt = (1/Δt) d/ds) are named apart.
"""

from __future__ import annotations

import numpy as np

# Rows: basis weights of (θ̂_{i-1}, θ̂_i, θ̂_{i+1}, θ̂_{i+2}) as polynomials in s.
_M = np.array(
    [
        [1.0, 4.0, 1.0, 0.0],
        [-3.0, 0.0, 3.0, 0.0],
        [3.0, -6.0, 3.0, 0.0],
        [-1.0, 3.0, -3.0, 1.0],
    ]
) / 6.0


def basis(s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Basis weights and their first and second s-derivatives, each (m, 4)."""
    s = np.atleast_1d(np.asarray(s, float))
    powers = np.stack([np.ones_like(s), s, s**2, s**3], axis=-1)
    d_powers = np.stack([np.zeros_like(s), np.ones_like(s), 2 * s, 3 * s**2], axis=-1)
    dd_powers = np.stack([np.zeros_like(s), np.zeros_like(s), 2 * np.ones_like(s), 6 * s], axis=-1)
    return powers @ _M, d_powers @ _M, dd_powers @ _M


def matrices_at(tau, n_segments: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(m, n+3) matrices P, dP, ddP at positions ``tau`` (m,) in units of Δt.

    θ = P @ ctrl, dθ/ds = dP @ ctrl, d²θ/ds² = ddP @ ctrl, so
    θ̇ = dP @ ctrl / Δt and θ̈ = ddP @ ctrl / Δt². τ = n is the end.
    """
    tau = np.atleast_1d(np.asarray(tau, float))
    m = tau.size
    seg = np.clip(np.floor(tau).astype(int), 0, n_segments - 1)
    B, dB, ddB = basis(tau - seg)
    P = np.zeros((m, n_segments + 3))
    dP = np.zeros_like(P)
    ddP = np.zeros_like(P)
    rows = np.arange(m)
    for j in range(4):
        P[rows, seg + j] = B[:, j]
        dP[rows, seg + j] = dB[:, j]
        ddP[rows, seg + j] = ddB[:, j]
    return P, dP, ddP


def uniform_grid(n_segments: int, per_segment: int) -> np.ndarray:
    """Positions τ (in units of Δt) of a uniform grid, ``per_segment = 1`` for the knots."""
    return np.arange(n_segments * per_segment + 1) / per_segment


def evaluate(ctrl, dt: float, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """θ, θ̇, θ̈ at times t ∈ [0, nΔt] (rad, rad/s, rad/s²), each (m,)."""
    ctrl = np.asarray(ctrl, float)
    P, dP, ddP = matrices_at(np.asarray(t, float) / dt, ctrl.size - 3)
    return P @ ctrl, dP @ ctrl / dt, ddP @ ctrl / dt**2


def fit(times, theta, n_segments: int, dt: float) -> np.ndarray:
    """Least-squares control points (n+3,) reproducing samples ``theta`` at ``times``."""
    P, _, _ = matrices_at(np.asarray(times, float) / dt, n_segments)
    return np.linalg.lstsq(P, np.asarray(theta, float), rcond=None)[0]

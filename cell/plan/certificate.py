"""An upper bound on the best achievable smallest margin, from the release instant alone.

At t_t the motion must be at (θ_t, θ̇_t), fixed by the goal; only θ̈ is free.
Every row of (4)–(9) is linear in θ̈ there, so the largest smallest slack at
that one instant, max over θ̈ of min over rows, is a small LP — and no motion
can end better than it. The gap of a plan is this bound minus the plan's
smallest margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import GROUPS, ConstraintSet
from ..model.forms import A, features


@dataclass(frozen=True)
class Certificate:
    upper_bound: float  # normalised margin
    theta_ddot: float  # rad/s², the release acceleration attaining it
    binding: tuple[str, ...]  # rows that meet at the bound


def release_bound(cons: ConstraintSet, theta_t: float, theta_dot_t: float) -> Certificate:
    """max_θ̈ min_k slack_k(θ_t, θ̇_t, θ̈) over the rows that apply for θ̇ ≥ 0."""
    rows = cons.forward_rows if theta_dot_t >= 0 else np.flatnonzero(cons.speed_side <= 0)
    C = cons.coeffs[rows]
    f = features(theta_t, theta_dot_t, 0.0)[0]
    slope, offset = C[:, A], C @ f  # slack_k = slope_k θ̈ + offset_k
    # min_k of lines is concave and piecewise linear in θ̈: its maximum is at a
    # crossing of two lines of opposite slope (or anywhere, if all are flat)
    up, down = slope > 0, slope < 0
    if not up.any() or not down.any():
        if np.all(slope == 0):
            return Certificate(float(offset.min()), 0.0, tuple(cons.names[rows[k]] for k in np.flatnonzero(offset == offset.min())))
        return Certificate(np.inf, np.nan, ())  # θ̈ unbounded one way (cannot happen with torque limits)
    i, j = np.nonzero(up[:, None] & down[None, :])
    candidates = (offset[j] - offset[i]) / (slope[i] - slope[j])
    values = np.min(slope[None, :] * candidates[:, None] + offset[None, :], axis=1)
    best = int(np.argmax(values))
    a_star, bound = float(candidates[best]), float(values[best])
    slack = slope * a_star + offset
    binding = tuple(cons.names[rows[k]] for k in np.flatnonzero(slack <= bound + 1e-9))
    return Certificate(bound, a_star, binding)


__all__ = ["Certificate", "release_bound", "GROUPS"]

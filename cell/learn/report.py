"""Learning values as JSON-ready dicts (SI, radians; errors in mm, deg, m/s as the paper's Fig. 7)."""

from __future__ import annotations

import math

import numpy as np

from .virtual_goal import GoalError


def state_dict(z) -> dict | None:
    """z = (x, y, φ, ẏ) as {"x", "y", "phi", "ydot"}; None when missing or not finite."""
    if z is None or not np.all(np.isfinite(z)):
        return None
    return {"x": float(z[0]), "y": float(z[1]), "phi": float(z[2]), "ydot": float(z[3])}


def error_dict(e: GoalError | None) -> dict | None:
    """A goal error as {"position_mm", "phi_deg", "ydot_mps"}."""
    if e is None:
        return None
    return {"position_mm": e.position_m * 1e3, "phi_deg": math.degrees(e.phi_rad), "ydot_mps": e.ydot_mps}

"""JSON has no NaN or infinity: the one helper that turns a number into what a JSON value may be."""

from __future__ import annotations

import math


def finite_or_none(x) -> float | None:
    """``x`` as a float, or None when it is None, NaN or infinite."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None

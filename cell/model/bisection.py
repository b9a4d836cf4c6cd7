"""The edge of a set on a line by bisection: the one helper behind every window edge and flight-time edge."""

from __future__ import annotations

from collections.abc import Callable


def bisect_edge(inside: Callable[[float], bool], v_out: float, v_in: float, tol: float = 0.0,
                steps: int | None = None) -> tuple[float, float]:
    """Bisect between ``v_out`` (``inside`` false) and ``v_in`` (true): (the last inside, the last outside value).

    Stops when they are within ``tol`` of each other, or after ``steps`` halvings (None: no limit). Only the
    sign of ``inside`` is used, so the set need only be an interval between the two ends.
    """
    k = 0
    while abs(v_in - v_out) > tol and (steps is None or k < steps):
        mid = 0.5 * (v_in + v_out)
        if mid == v_in or mid == v_out:  # the ends are neighbours in floating point: no halving is left
            if mid == v_out and inside(mid):  # v_out may be inside when only a coarser test ruled it out
                v_in = mid
            break
        if inside(mid):
            v_in = mid
        else:
            v_out = mid
        k += 1
    return v_in, v_out

"""The edge of a set on a line by bisection: the one helper behind every window edge and flight-time edge."""

from __future__ import annotations

from collections.abc import Callable

GALLOP = 3  # steps a guided search walks out from its guess (1, 2, 4 cells) before it narrows what it has


def bisect_edge(inside: Callable[[float], bool], v_out: float, v_in: float, tol: float = 0.0,
                steps: int | None = None, guess: float | None = None) -> tuple[float, float]:
    """Bisect between ``v_out`` (``inside`` false) and ``v_in`` (true): (the last inside, the last outside value).

    Stops when they are within ``tol`` of each other, or after ``steps`` halvings (None: no limit). Only the
    sign of ``inside`` is used, so the set need only be an interval between the two ends.

    ``guess``: where the edge is expected (a neighbour's edge, say). The answer is still one the plain
    bisection gives — two neighbouring points of its lattice (the points its halvings of [v_out, v_in] can
    reach, to the last bit), one inside and one outside, both evaluated — but found by looking next to the
    guess first: two calls of ``inside`` when the guess is in the right cell, instead of one per halving.
    Where the set is an interval (a single edge between the ends) that is the plain bisection's answer
    exactly; a poor guess costs a few calls more (:data:`GALLOP`), never a different kind of answer.
    """
    if guess is not None and steps is None and tol > 0.0 and min(v_out, v_in) < guess < max(v_out, v_in):
        found = _guided(inside, v_out, v_in, tol, guess)
        if found is not None:
            return found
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


class _OffLattice(Exception):
    """The plain bisection would not halve to one depth everywhere (floating point at its end): do not guess."""


class _Lattice:
    """The points the plain bisection of [v_out, v_in] can reach: index 0 is v_out, ``size`` is v_in."""

    def __init__(self, v_out: float, v_in: float, tol: float):
        self.v_out, self.v_in, self.tol = v_out, v_in, tol
        depth, a, b = 0, v_out, v_in
        while abs(b - a) > tol:  # the depth of the plain loop (the same on every path: checked in ``at``)
            a, depth = 0.5 * (a + b), depth + 1
            if depth > 60:
                raise _OffLattice
        self.depth, self.size = depth, 1 << depth
        self._memo: dict[int, float] = {0: v_out, self.size: v_in}

    def at(self, i: int) -> float:
        """The lattice point i, computed by the plain bisection's own halvings (so equal to its, bit for bit)."""
        if i in self._memo:
            return self._memo[i]
        lo_i, hi_i, a, b = 0, self.size, self.v_out, self.v_in
        for level in range(self.depth):
            if abs(b - a) <= self.tol:
                raise _OffLattice
            mid_i, mid = (lo_i + hi_i) // 2, 0.5 * (b + a)
            if mid == a or mid == b:
                raise _OffLattice
            self._memo.setdefault(mid_i, mid)
            if i == mid_i:
                if level == self.depth - 1 and max(abs(mid - a), abs(b - mid)) > self.tol:
                    raise _OffLattice
                return mid
            lo_i, hi_i, a, b = (lo_i, mid_i, a, mid) if i < mid_i else (mid_i, hi_i, mid, b)
        raise _OffLattice


def _guided(inside, v_out: float, v_in: float, tol: float, guess: float) -> tuple[float, float] | None:
    """The plain bisection's answer found from ``guess`` outward (see :func:`bisect_edge`); None: not applicable."""
    try:
        lattice = _Lattice(v_out, v_in, tol)
        n = lattice.size
        known: dict[int, bool] = {0: False, n: True}

        def f(i: int) -> bool:
            if i not in known:
                known[i] = bool(inside(lattice.at(i)))
            return known[i]

        g = min(max(int((guess - v_out) / (v_in - v_out) * n), 0), n - 1)  # the cell [g, g + 1] holding the guess
        lo, hi = 0, n  # outside at lo, inside at hi
        if f(g):
            hi, up = g, False  # the edge lies towards v_out
        elif f(g + 1):
            lo, hi, up = g, g + 1, True
        else:
            lo, up = g + 1, True  # ... towards v_in
        step = 1
        for _ in range(GALLOP):  # walk out from the guess while the edge is not bracketed next to it
            if hi - lo <= 1:
                break
            j = min(lo + step, hi - 1) if up else max(hi - step, lo + 1)
            if f(j):
                hi = j
            else:
                lo = j
            step *= 2
        while hi - lo > 1:  # then halve what is left
            j = (lo + hi) // 2
            if f(j):
                hi = j
            else:
                lo = j
        return lattice.at(hi), lattice.at(lo)
    except _OffLattice:
        return None

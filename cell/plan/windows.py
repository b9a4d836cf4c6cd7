"""The ẏ windows of a goal: for which vertical velocities at (x, y, φ) a feasible throw exists.

The task layer asks this of every goal before it picks ẏ (apex, clearance,
steepest approach). For each ẏ on a grid the phase-plane program (start-angle
search included, coarse grid, no trajectory) gives the best smallest
normalised margin over every release that reaches the goal; a window is a
run of ẏ where it is positive, its ends refined by bisection.

A window needs only the sign of the margin, which :func:`feasible_at` finds
far more cheaply than the margin itself (most grid ẏ have no release at all,
or one whose release-instant bound rules it out; a feasible one needs only
the first feasible motion of the search). ``exact=False`` asks for the
windows alone: the grid's margins are then computed when asked for
(:meth:`YdotWindows.margin_at_grid`, ``margin``), each exactly as
:func:`margin_at` gives it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..model import ThrowModel, throw_constraints
from ..model.bisection import bisect_edge
from .certificate import release_bound
from .convex import ConvexOptions, best_motion, search_start_angle


@dataclass(frozen=True, eq=False)
class YdotWindows:
    """Feasible intervals of ẏ [m/s] at a goal (x [m], y [m], φ [rad]).

    ``grid`` (n,) ẏ samples, ``feasible`` (n,) whether a feasible throw exists at each; ``margin`` (n,) the
    best smallest normalised margin there (−inf where no release reaches the goal within the arm's limits);
    ``windows`` the feasible intervals, ``window_margins`` the smallest margin sampled inside each,
    ``best_ydot`` the ẏ of the largest. Margins not yet known are computed when first asked for (with the
    model and options the windows were found with; see the module docstring).
    """

    x: float
    y: float
    phi: float
    windows: tuple[tuple[float, float], ...]
    grid: np.ndarray
    feasible: np.ndarray
    known: dict[int, float] = field(repr=False)  # grid index → margin, as far as computed
    model: ThrowModel | None = field(default=None, repr=False)
    options: ConvexOptions = field(default_factory=ConvexOptions, repr=False)

    def margin_at_grid(self, i: int) -> float:
        """The margin at ``grid[i]`` (:func:`margin_at`), computed once."""
        i = int(i)
        if i not in self.known:
            if self.model is None:
                raise ValueError("the margins of these windows were not kept, and no model is at hand to compute them")
            self.known[i] = margin_at(self.model, self.x, self.y, self.phi, float(self.grid[i]), self.options)
        return self.known[i]

    @cached_property
    def margin(self) -> np.ndarray:
        return np.array([self.margin_at_grid(i) for i in range(self.grid.size)])

    @property
    def window_margins(self) -> tuple[float, ...]:
        return tuple(float(min(self.margin_at_grid(i) for i in range(start, stop))) for start, stop in _runs(self.feasible))

    @property
    def best_ydot(self) -> float | None:
        return float(self.grid[int(np.argmax(self.margin))]) if self.feasible.any() else None

    def margin_interp(self, ydot: float, missing: float = -1.0) -> float:
        """``np.interp(ydot, grid, margin)`` with ``missing`` for −inf margins, computing only the two margins it reads."""
        j = int(np.searchsorted(self.grid, ydot))
        values = np.full(self.grid.size, np.nan)
        for i in {max(j - 1, 0), min(j, self.grid.size - 1)}:
            m = self.margin_at_grid(i)
            values[i] = m if np.isfinite(m) else missing
        return float(np.interp(ydot, self.grid, values))


def reach_speed(model: ThrowModel, y: float) -> float:
    """An upper bound on |ẏ| at height y [m]: the fastest release, falling from the highest release point."""
    rho = np.hypot(model.arm.radius_max, model.d)
    v = model.arm.theta_dot_max * rho
    return float(np.sqrt(max(v * v + 2.0 * model.gravity * (rho - y), 0.0)))


def margin_at(model: ThrowModel, x: float, y: float, phi: float, ydot: float, options: ConvexOptions) -> float:
    """Best smallest normalised margin of any throw to (x, y, φ, ẏ); −inf when out of reach."""
    best = -np.inf
    for root in model.feasible_releases([x, y, phi, ydot]):
        best = max(best, best_motion(model, root.u, options, final=False)[0].solution.smallest)
    return best


def feasible_at(model: ThrowModel, x: float, y: float, phi: float, ydot: float, options: ConvexOptions) -> bool:
    """Whether some throw to (x, y, φ, ẏ) has a feasible motion: a positive smallest margin, found cheaply.

    A window's edge needs only the sign. A release whose certificate (the best
    smallest margin any motion could have at the release instant) is not
    positive is out at once: this decides most ẏ just outside a window
    without a single solve. Otherwise the searches of :func:`best_motion` run
    in its order — the monotone start-angle search of every release first,
    then the finer one and the wind-ups where it does not certify — each
    stopping at the first motion it finds with a positive smallest margin
    (``until_feasible``). Where none is found every search has run in full,
    and the answer is :func:`margin_at` > 0.
    """
    roots = model.feasible_releases([x, y, phi, ydot])
    roots = [r for r in roots
             if release_bound(throw_constraints(model, float(r.u[2])), float(r.u[0]), float(r.u[1])).upper_bound > 0]
    monos = []
    for root in roots:
        mono = search_start_angle(model, root.u, options, final=False, until_feasible=True)
        if mono.solution.smallest > 0:
            return True
        monos.append(mono)
    return any(best_motion(model, r.u, options, final=False, mono=m, until_feasible=True)[0].solution.smallest > 0
               for r, m in zip(roots, monos))


def ydot_windows(
    model: ThrowModel, x: float, y: float, phi: float, step: float = 0.2, tol: float = 1e-3,
    options: ConvexOptions = ConvexOptions(), exact: bool = True, hints=(),
) -> YdotWindows:
    """Scan ẏ in steps of ``step`` [m/s] over everything the arm can reach, refine the edges to ``tol``.

    ``exact``: compute every grid margin now; otherwise only the sign (:func:`feasible_at`), the margins when
    asked for. ``hints``: ẏ [m/s] where edges are expected (a neighbouring goal's, say): an edge's bisection
    looks there first (:func:`~cell.model.bisection.bisect_edge` with a ``guess``), for the same edge.
    """
    limit = reach_speed(model, y)
    n = int(np.floor(limit / step))
    grid = step * np.arange(-n, n + 1)
    if exact:
        known = {i: margin_at(model, x, y, phi, float(v), options) for i, v in enumerate(grid)}
        ok = np.array([known[i] > 0 for i in range(grid.size)], bool)
    else:
        known = {}
        ok = np.array([feasible_at(model, x, y, phi, float(v), options) for v in grid], bool)
    windows = []
    for start, stop in _runs(ok):
        lo = grid[start] if start == 0 else _edge(model, x, y, phi, grid[start - 1], grid[start], tol, options, hints)
        hi = grid[stop - 1] if stop == grid.size else _edge(model, x, y, phi, grid[stop], grid[stop - 1], tol, options, hints)
        windows.append((float(lo), float(hi)))
    return YdotWindows(x, y, phi, tuple(windows), grid, ok, known, model, options)


def _runs(ok: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of every run of True in ``ok``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(int), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]


def _edge(model, x, y, phi, v_out, v_in, tol, options, hints=()) -> float:
    """Bisect between an infeasible and a feasible ẏ (from a hint between them, if any); returns the feasible end."""
    return bisect_edge(lambda v: feasible_at(model, x, y, phi, v, options), v_out, v_in, tol,
                       guess=hint_between(hints, v_out, v_in))[0]


def hint_between(hints, a: float, b: float) -> float | None:
    """The hint strictly between a and b nearest to their middle (None: none)."""
    inside = [float(h) for h in hints if min(a, b) < h < max(a, b)]
    return min(inside, key=lambda h: abs(h - 0.5 * (a + b))) if inside else None

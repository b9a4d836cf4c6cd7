"""The ẏ windows of a goal: for which vertical velocities at (x, y, φ) a feasible throw exists.

The task layer asks this of every goal before it picks ẏ (apex, clearance,
steepest approach). For each ẏ on a grid the phase-plane program (start-angle
search included, coarse grid, no trajectory) gives the best smallest
normalised margin over every release that reaches the goal; a window is a
run of ẏ where it is positive, its ends refined by bisection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ThrowModel, throw_constraints
from ..model.bisection import bisect_edge
from .certificate import release_bound
from .convex import ConvexOptions, best_motion, search_start_angle


@dataclass(frozen=True)
class YdotWindows:
    """Feasible intervals of ẏ [m/s] at a goal (x [m], y [m], φ [rad]).

    ``grid`` (n,) ẏ samples and ``margin`` (n,) the best smallest normalised
    margin there (−inf where no release reaches the goal within the arm's
    limits); ``windows`` the feasible intervals, ``window_margins`` the
    smallest margin sampled inside each, ``best_ydot`` the ẏ of the largest.
    """

    x: float
    y: float
    phi: float
    windows: tuple[tuple[float, float], ...]
    window_margins: tuple[float, ...]
    grid: np.ndarray
    margin: np.ndarray
    best_ydot: float | None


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
    """Whether any throw to (x, y, φ, ẏ) has a positive margin: :func:`margin_at` > 0, found cheaply.

    A window's edge needs only the sign. A release whose certificate (the best
    smallest margin any motion could have at the release instant) is not
    positive is out at once. The monotone start-angle search on
    its coarse grid is a small part of what :func:`best_motion` may do (a
    finer grid, then wind-ups, when the monotone optimum is not certified);
    as soon as it finds a positive margin for some release the answer is yes.
    """
    roots = model.feasible_releases([x, y, phi, ydot])
    # no motion at all (wind-ups included) beats the bound at the release instant: where it is not positive,
    # that release is out; this decides most ẏ just outside a window without a single solve
    roots = [r for r in roots
             if release_bound(throw_constraints(model, float(r.u[2])), float(r.u[0]), float(r.u[1])).upper_bound > 0]
    monos = []
    for root in roots:
        mono = search_start_angle(model, root.u, options, final=False)
        if mono.solution.smallest > 0:
            return True
        monos.append(mono)
    return any(best_motion(model, r.u, options, final=False, mono=m)[0].solution.smallest > 0 for r, m in zip(roots, monos))


def ydot_windows(
    model: ThrowModel, x: float, y: float, phi: float, step: float = 0.2, tol: float = 1e-3,
    options: ConvexOptions = ConvexOptions(),
) -> YdotWindows:
    """Scan ẏ in steps of ``step`` [m/s] over everything the arm can reach, refine the edges to ``tol``."""
    limit = reach_speed(model, y)
    n = int(np.floor(limit / step))
    grid = step * np.arange(-n, n + 1)
    margin = np.array([margin_at(model, x, y, phi, float(v), options) for v in grid])
    ok = margin > 0
    windows, mins = [], []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(int), [0]])))
    for start, stop in zip(edges[::2], edges[1::2]):
        lo = grid[start] if start == 0 else _edge(model, x, y, phi, grid[start - 1], grid[start], tol, options)
        hi = grid[stop - 1] if stop == grid.size else _edge(model, x, y, phi, grid[stop], grid[stop - 1], tol, options)
        windows.append((float(lo), float(hi)))
        mins.append(float(margin[start:stop].min()))
    best = float(grid[int(np.argmax(margin))]) if ok.any() else None
    return YdotWindows(x, y, phi, tuple(windows), tuple(mins), grid, margin, best)


def _edge(model, x, y, phi, v_out, v_in, tol, options) -> float:
    """Bisect between an infeasible and a feasible ẏ; returns the feasible end."""
    return bisect_edge(lambda v: feasible_at(model, x, y, phi, v, options), v_out, v_in, tol)[0]

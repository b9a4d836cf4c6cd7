"""Ballistic flight after release: z = g(u) (eq 11), its Jacobian and inverse.

u = (θ_t, θ̇_t, r, t_f): release angle and speed, throwing radius, flight time.
z = (x, y, φ, ẏ): the part's CoM position, orientation and vertical velocity
t_f after release, in the paper's plane (x right, y up, origin at the pivot).

At release the CoM is at p = R(θ_t) (r, d) and moves with v = θ̇_t ẑ × p; the
part turns at θ̇_t, so φ(t) = θ_t + θ̇_t t (φ is the angle of the part's u–v
frame, which lies along the arm while it rides on it).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .bisection import bisect_edge
from .scalar import brentq, minimize_bounded
from .tolerances import TOL

TWO_PI = 2.0 * np.pi
SPEED_CAP = 4.0  # the inverse searches release speeds up to this multiple of θ̇_max
FAST = 1.25  # feasible roots only: cells beyond this multiple of θ̇_max (or of the radius range) are not refined
MEMO_SIZE = 4096  # inverses remembered (a compile asks for the same goal from its windows, its probes and its plans)


def wrap_angle(angle):
    """Angle(s) wrapped to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, float), TWO_PI)


def release_state(theta_t: float, theta_dot_t: float, radius: float, d: float):
    """CoM position p and velocity v at release, each (2,) float, m and m/s."""
    c, s = np.cos(theta_t), np.sin(theta_t)
    p = np.array([radius * c - d * s, radius * s + d * c])
    v = theta_dot_t * np.array([-p[1], p[0]])
    return p, v


def flight_states(u, d: float, gravity: float, t) -> np.ndarray:
    """(n, 6) states (x, y, φ, ẋ, ẏ, φ̇) at times ``t`` [s] after release."""
    theta_t, w, r, _ = np.asarray(u, float)
    p, v = release_state(theta_t, w, r, d)
    t = np.atleast_1d(np.asarray(t, float))
    x = p[0] + v[0] * t
    y = p[1] + v[1] * t - 0.5 * gravity * t**2
    phi = theta_t + w * t
    return np.stack([x, y, phi, np.full_like(t, v[0]), v[1] - gravity * t, np.full_like(t, w)], axis=-1)


def flight_map(u, d: float, gravity: float) -> np.ndarray:
    """z = g(u): (4,) float (x [m], y [m], φ [rad, unwrapped], ẏ [m/s])."""
    theta_t, w, r, T = np.asarray(u, float)
    c, s = np.cos(theta_t), np.sin(theta_t)
    px, py = r * c - d * s, r * s + d * c
    return np.array(
        [px - w * T * py, py + w * T * px - 0.5 * gravity * T**2, theta_t + w * T, w * px - gravity * T]
    )


def flight_jacobian(u, d: float, gravity: float) -> np.ndarray:
    """(4, 4) ∂z/∂u, rows (x, y, φ, ẏ), columns (θ_t, θ̇_t, r, t_f)."""
    theta_t, w, r, T = np.asarray(u, float)
    c, s = np.cos(theta_t), np.sin(theta_t)
    px, py = r * c - d * s, r * s + d * c
    wT = w * T
    return np.array(
        [
            [-py - wT * px, -T * py, c - wT * s, -w * py],
            [px - wT * py, T * px, s + wT * c, w * px - gravity * T],
            [1.0, T, 0.0, w],
            [-w * py, px, w * c, -gravity],
        ]
    )


def goal_residual(u, goal, d: float, gravity: float) -> np.ndarray:
    """g(u) − z_goal with the orientation error wrapped to (−π, π]."""
    res = flight_map(u, d, gravity) - np.asarray(goal, float)
    res[2] = wrap_angle(res[2])
    return res


@dataclass(frozen=True)
class FlightBox:
    """Bounds on u within which a release is physically available."""

    theta_min: float
    theta_max: float
    theta_dot_max: float
    radius_min: float
    radius_max: float
    flight_time_max: float = 2.0

    def violations(self, u) -> list[str]:
        """Human-readable reasons u lies outside the box (empty when inside)."""
        theta_t, w, r, T = u
        out = []
        if theta_t < self.theta_min or theta_t > self.theta_max:
            out.append(
                f"release angle {np.degrees(theta_t):.1f}° outside the joint limits "
                f"[{np.degrees(self.theta_min):.1f}°, {np.degrees(self.theta_max):.1f}°]"
            )
        if w > self.theta_dot_max:
            out.append(f"release speed {w:.2f} rad/s exceeds θ̇_max {self.theta_dot_max:.2f} rad/s")
        if r < self.radius_min or r > self.radius_max:
            out.append(
                f"throwing radius {r * 1e3:.1f} mm outside the arm's range "
                f"[{self.radius_min * 1e3:.1f}, {self.radius_max * 1e3:.1f}] mm"
            )
        if T > self.flight_time_max:
            out.append(f"flight time {T:.3f} s exceeds {self.flight_time_max:.3f} s")
        return out


@dataclass(frozen=True)
class FlightRoot:
    """One solution u of g(u) = z_goal, with the box limits it breaks (if any)."""

    u: np.ndarray
    revolutions: int  # whole turns added in flight beyond the goal's φ
    residual: float
    violations: tuple[str, ...] = field(default=())

    @property
    def feasible(self) -> bool:
        return not self.violations


def _branches(T, goal, d, gravity):
    """For flight times T (m,), the two branches of release speed and radius.

    From the ẏ and y equations the release position's height is
    p_y = y − ẏ T − g T²/2; with σ = θ̇ T, p_x = x + σ p_y, and ẏ's equation
    gives T p_y θ̇² + x θ̇ − (ẏ + g T) = 0: a quadratic in θ̇.
    Returns ω (2, m), θ (2, m) and r (2, m), NaN where no real solution.
    """
    x, y, _, ydot = goal
    py = y - ydot * T - 0.5 * gravity * T**2
    qa = T * py
    qc = -(ydot + gravity * T)
    disc = x * x - 4.0 * qa * qc
    # the rest only where the quadratic has real roots (at most flight times it has none), element for
    # element the arithmetic of the whole grid: the same floats where they are kept
    ok = np.flatnonzero(disc >= 0)
    T, py, qa, qc = T[ok], py[ok], qa[ok], qc[ok]
    sq = np.sqrt(disc[ok])
    sgn = 1.0 if x >= 0 else -1.0
    q = -0.5 * (x + sgn * sq)
    with np.errstate(divide="ignore", invalid="ignore"):
        w_regular = np.where(q != 0, qc / q, np.nan)  # continuous through p_y = 0
        w_far = np.where(qa != 0, q / qa, np.nan)  # blows up as p_y → 0
    omegas = np.stack([w_regular, w_far])
    px = x + omegas * T * py
    rho2 = px**2 + py**2
    r = np.sqrt(np.where(rho2 >= d * d, rho2 - d * d, np.nan))
    good = (omegas > 0) & np.isfinite(r)
    out = np.full((3, 2, disc.size), np.nan)  # ω, θ, r on the whole grid, NaN where invalid
    branch, i = np.nonzero(good)
    cols = ok[i]
    out[0, branch, cols] = omegas[branch, i]
    out[2, branch, cols] = r[branch, i]
    # the angles only where the branch is valid: arctan2 is the costly part
    out[1, branch, cols] = np.arctan2(py[i], px[branch, i]) - np.arctan2(d, r[branch, i])
    return out[0], out[1], out[2]


def _branch_at(t: float, branch: int, goal, d: float, gravity: float):
    """Scalar :func:`_branches` for one branch: (ω, θ, r), or None where invalid."""
    x, y, _, ydot = goal
    py = y - ydot * t - 0.5 * gravity * t * t
    qa, qc = t * py, -(ydot + gravity * t)
    disc = x * x - 4.0 * qa * qc
    if disc < 0:
        return None
    q = -0.5 * (x + math.copysign(math.sqrt(disc), x if x != 0 else 1.0))
    if branch == 0:
        w = qc / q if q != 0 else math.nan
    else:
        w = q / qa if qa != 0 else math.nan
    if not (w > 0) or not math.isfinite(w):
        return None
    px = x + w * t * py
    rho2 = px * px + py * py
    if rho2 < d * d:
        return None
    r = math.sqrt(rho2 - d * d)
    return w, math.atan2(py, px) - math.atan2(d, r), r


def _phi_residual(t, branch, goal, d, gravity, k, near):
    """Orientation residual at flight time t on a branch, brought next to ``near`` modulo 2π."""
    b = _branch_at(t, branch, goal, d, gravity)
    if b is None:
        return math.nan
    val = b[1] + b[0] * t - goal[2] - TWO_PI * k
    return math.pi - ((math.pi - (val - near)) % TWO_PI) + near


def _polish(u, goal, d, gravity, iterations=8):
    """Newton on the full 4×4 system (the scalar search is only to ~1e-12 in T)."""
    u = np.array(u, float)
    for _ in range(iterations):
        res = goal_residual(u, goal, d, gravity)
        if np.max(np.abs(res)) < 1e-14:
            break
        try:
            u = u - np.linalg.solve(flight_jacobian(u, d, gravity), res)
        except np.linalg.LinAlgError:
            break
    return u


_memo: OrderedDict = OrderedDict()


def flight_inverse(goal, d: float, gravity: float, box: FlightBox, samples: int = 4000,
                   feasible_only: bool = False) -> list[FlightRoot]:
    """Every u with g(u) = goal (see :func:`_flight_inverse`), remembered.

    The inverse is a pure function of its arguments: an answer asked for again (the compiler asks for one
    goal from its ẏ windows, its clearance probes and its plans) is the list found the first time, its
    roots' ``u`` read-only. The last ``MEMO_SIZE`` answers are kept.
    """
    goal = np.asarray(goal, float)
    key = (goal.tobytes(), float(d), float(gravity), box, int(samples), bool(feasible_only))
    found = _memo.get(key)
    if found is None:
        found = tuple(_flight_inverse(goal, d, gravity, box, samples, feasible_only))
        for root in found:
            root.u.setflags(write=False)
        _memo[key] = found
        if len(_memo) > MEMO_SIZE:
            _memo.popitem(last=False)
    else:
        _memo.move_to_end(key)
    return list(found)


def _flight_inverse(goal, d: float, gravity: float, box: FlightBox, samples: int = 4000,
                    feasible_only: bool = False) -> list[FlightRoot]:
    """Every u with g(u) = goal and 0 < t_f ≤ box.flight_time_max, θ̇_t > 0.

    Release speeds are searched up to SPEED_CAP·θ̇_max. Roots outside the rest
    of the box are returned too, with the limits they break, so a caller can
    say why a goal is out of reach. Sorted: feasible first, then by flight time.

    Method: for each t_f the ẏ and y equations fix the release height and a
    quadratic gives two branches of θ̇_t (and so θ_t, r); the orientation
    residual is scanned on ``samples`` flight times per branch, each sign
    change is refined (brentq), near-zero minima are examined for close pairs
    and tangencies, and every candidate is polished by Newton on the full 4×4
    system. Runs of valid samples are extended to their exact ends, where the
    two branches fold into each other.

    With ``feasible_only`` only the roots inside the box are returned (the
    planners' question), found the same way; candidates whose bracket lies
    wholly beyond :data:`FAST` θ̇_max, or whose radius is far outside the arm's
    range, are not refined at all — most roots of a goal are such fast ones
    (extra revolutions in flight).
    """
    goal = np.asarray(goal, float)
    scalars, d, gravity = tuple(goal.tolist()), float(d), float(gravity)  # the goal as Python floats
    T = _grid(box.flight_time_max, samples)
    omegas, thetas, radii = _branches(T, goal, d, gravity)
    roots: list[FlightRoot] = []
    # Releases many times faster than the arm can go are not worth finding:
    # the slowest of them is enough to say why a goal is out of reach.
    omega_cap = SPEED_CAP * box.theta_dot_max
    for branch in range(2):
        valid = np.isfinite(omegas[branch]) & (omegas[branch] <= omega_cap)
        # contiguous runs of valid samples, each extended to its exact ends: a
        # root often sits where the two branches fold into each other (the
        # discriminant vanishing), between the last valid sample and the next.
        edges = np.flatnonzero(valid[1:] != valid[:-1]) + 1  # where a run starts or stops, then the grid's ends
        edges = np.concatenate([[0] if valid[0] else [], edges, [valid.size] if valid[-1] else []]).astype(int)
        for start, stop in zip(edges[::2], edges[1::2]):
            ends = []  # (t, ω, θ, r) where the run ends exactly, before its first and after its last sample
            for t_out, t_in in ((start - 1, start), (stop, stop - 1)):
                b = None
                # (a run cut by the speed cap ends far beyond θ̇_max: no feasible root needs that end)
                capped = 0 <= t_out < T.size and np.isfinite(omegas[branch, t_out])
                if 0 <= t_out < T.size and not (feasible_only and capped):
                    t_edge = _edge(T[t_out], T[t_in], branch, scalars, d, gravity)
                    b = _branch_at(t_edge, branch, scalars, d, gravity)
                ends.append(None if b is None else np.array([[t_edge, b[0], b[1], b[2]]]))
            run = np.stack([T[start:stop], omegas[branch, start:stop], thetas[branch, start:stop],
                            radii[branch, start:stop]], axis=1)
            # with an end before the run, the end after it goes in before its last sample, as it always has (the
            # roots found depend on the order; changing it changes which fast roots far beyond θ̇_max are found)
            parts = (ends[0], run[:-1], ends[1], run[-1:]) if ends[0] is not None else (run, ends[1])
            run = np.concatenate([e for e in parts if e is not None])
            if len(run) < 2:
                continue
            t_run, om, th, rr = run[:, 0], run[:, 1], run[:, 2], run[:, 3]
            # where no feasible root can be: the speed, or the radius, far out of the box at both ends of a cell
            hopeless = ((np.minimum(om[:-1], om[1:]) > FAST * box.theta_dot_max)
                        | (np.maximum(rr[:-1], rr[1:]) < box.radius_min / FAST)
                        | (np.minimum(rr[:-1], rr[1:]) > box.radius_max * FAST)) if feasible_only else None
            if hopeless is not None and hopeless.all():
                continue  # no sign change or touch is looked at in a hopeless cell: nothing to find in this run
            phi = np.unwrap(th) + om * t_run
            g = phi - goal[2]  # f of revolution k is g − 2πk (the same floats as phi − goal[2] − TWO_PI·k)
            k_lo = int(np.floor((phi.min() - goal[2]) / TWO_PI))
            k_hi = int(np.ceil((phi.max() - goal[2]) / TWO_PI))
            for k, kind, j in _in_scan_order(*_candidate_cells(g, k_lo, k_hi, hopeless)):
                # the scalar searches on Python floats (the same arithmetic as on numpy's, at a fraction of the cost)
                f_j = float(g[j] - TWO_PI * k)
                if kind == 0:
                    candidates = [_refine(float(t_run[j]), float(t_run[j + 1]), branch, scalars, d, gravity, k, f_j,
                                          float(g[j + 1] - TWO_PI * k))]
                else:
                    candidates = _close_pair(float(t_run[j - 1]), float(t_run[j + 1]), branch, scalars, d, gravity,
                                             k, f_j)
                for t_root in candidates:
                    root = _root(t_root, branch, scalars, d, gravity, box)
                    if root is not None:
                        roots.append(root)
    roots = _dedupe(roots, box)
    return [r for r in roots if r.feasible] if feasible_only else roots


@lru_cache(maxsize=8)
def _grid(flight_time_max: float, samples: int) -> np.ndarray:
    """The scanned flight times (samples,) [s], read-only: the same few grids for every goal of a compile."""
    T = np.linspace(flight_time_max / samples, flight_time_max, samples)
    T.setflags(write=False)
    return T


def _candidate_cells(g: np.ndarray, k_lo: int, k_hi: int, hopeless):
    """Where the scan of a run looks closer, for every revolution k in [k_lo, k_hi] at once.

    The orientation residual of revolution k at the run's samples is f = g − 2πk. A cell j (samples j, j + 1)
    is a sign change of f when sign f_j · sign f_{j+1} ≤ 0, that is when 2πk lies in [min, max] of g_j, g_{j+1}
    (the sign of a floating-point difference is exact); a sample j is a touch when |f_j| < 0.05 is a local
    minimum of |f| — for the one k nearest g_j, since revolutions are 2π apart. Cells where no feasible root
    can be (``hopeless``, (n − 1,) bool, or None) are left out, as the loop over k did; most cells are.

    Returns (k, j) of the sign changes and (k, j) of the touches, four (m,) int arrays.
    """
    n = len(g)
    cells = np.arange(n - 1) if hopeless is None else np.flatnonzero(~hopeless)
    if cells.size == 0:
        empty = np.empty(0, np.int64)
        return empty, empty, empty, empty
    g0, g1 = g[cells], g[cells + 1]
    lo, hi = np.minimum(g0, g1), np.maximum(g0, g1)
    # the k with fl(2πk) in [lo, hi]: from floor(lo/2π) (a k below it is a whole turn short of lo) to
    # floor(hi/2π) + 1 (hi/2π may round down past the k with fl(2πk) = hi)
    k0 = np.maximum(np.floor(lo / TWO_PI).astype(np.int64), k_lo)
    k1 = np.minimum(np.floor(hi / TWO_PI).astype(np.int64) + 1, k_hi)
    cross_k, cross_j = [], []
    for offset in range(int(np.max(k1 - k0)) + 1):  # every k a cell can cross, a few at most
        k = k0 + offset
        c = TWO_PI * k
        hit = np.flatnonzero((k <= k1) & (lo <= c) & (c <= hi))
        cross_k.append(k[hit])
        cross_j.append(cells[hit])
    # touches: at the samples next to an open cell, the nearest revolution's |f| there and at the neighbours
    if hopeless is None:
        js = np.arange(1, n - 1)
    else:
        near = np.zeros(n, bool)
        near[cells] = near[cells + 1] = True
        js = np.flatnonzero(near[1:-1]) + 1
    k_near = np.rint(g[js] / TWO_PI).astype(np.int64)
    c = TWO_PI * k_near
    af = np.abs(g[js] - c)
    touch = ((af <= np.abs(g[js - 1] - c)) & (af <= np.abs(g[js + 1] - c)) & (af < 0.05)
             & (k_near >= k_lo) & (k_near <= k_hi))
    empty = [np.empty(0, np.int64)]
    return (np.concatenate(cross_k or empty), np.concatenate(cross_j or empty), k_near[touch], js[touch])


def _in_scan_order(cross_k, cross_j, touch_k, touch_j):
    """(k, kind, j) in the order the loop over k found them: by k, a k's sign changes (kind 0) before its
    touches (kind 1), each by j. The order matters: the first of two roots that merge is the one kept."""
    if cross_k.size + touch_k.size == 0:
        return []
    k = np.concatenate([cross_k, touch_k]).tolist()
    j = np.concatenate([cross_j, touch_j]).tolist()
    kind = [0] * cross_k.size + [1] * touch_k.size
    return sorted(zip(k, kind, j))


def _edge(t_out, t_in, branch, goal, d, gravity, iterations=60):
    """The flight time nearest ``t_out`` at which ``branch`` is still valid (bisection).

    :func:`~cell.model.bisection.bisect_edge` with ``steps=iterations`` on the validity test of
    :func:`_branch_at` written out on Python floats (no tuple, no angles): the same halvings, the same answer bit
    for bit, at a fraction of the calls' cost — a run's end is ~45 halvings to the last bit of t.
    """
    x, y, ydot = float(goal[0]), float(goal[1]), float(goal[3])
    xx, dd, half_g, sx = x * x, float(d) * float(d), 0.5 * float(gravity), (x if x != 0 else 1.0)
    gravity, far = float(gravity), branch != 0
    sqrt, copysign, isfinite = math.sqrt, math.copysign, math.isfinite

    def inside(t):  # _branch_at(t, branch, goal, d, gravity) is not None, operation for operation
        py = y - ydot * t - half_g * t * t
        qa, qc = t * py, -(ydot + gravity * t)
        disc = xx - 4.0 * qa * qc
        if disc < 0:
            return False
        q = -0.5 * (x + copysign(sqrt(disc), sx))
        if far:
            w = q / qa if qa != 0 else math.nan
        else:
            w = qc / q if q != 0 else math.nan
        if not (w > 0) or not isfinite(w):
            return False
        px = x + w * t * py
        return px * px + py * py >= dd

    return bisect_edge(inside, float(t_out), float(t_in), steps=iterations)[0]


def _root(t_root, branch, goal, d, gravity, box):
    b = _branch_at(t_root, branch, goal, d, gravity)
    if b is None:
        return None
    om, th, rr = b
    u = _polish([th, om, rr, t_root], goal, d, gravity)
    u[0] = wrap_angle(u[0])
    res = float(np.max(np.abs(goal_residual(u, goal, d, gravity))))
    if res > TOL.flight_residual or u[1] <= 0 or u[3] <= 0 or u[2] < 0:
        return None
    revolutions = int(np.round((flight_map(u, d, gravity)[2] - goal[2]) / TWO_PI))
    return FlightRoot(u, revolutions, res, tuple(box.violations(u)))


def _close_pair(t0, t1, branch, goal, d, gravity, k, f_mid):
    """Roots near a local minimum of |f| on [t0, t1]: both of a close pair, or the tangency."""
    sign = 1.0 if f_mid >= 0 else -1.0

    def f(t):
        return _phi_residual(t, branch, goal, d, gravity, k, f_mid)

    def objective(t):
        value = f(t)
        return sign * value if math.isfinite(value) else math.inf

    t_min = float(minimize_bounded(objective, (t0, t1), xatol=1e-13).x)
    f_min = f(t_min)
    if not math.isfinite(f_min) or sign * f_min > 0:
        return [t_min]  # no crossing: Newton from the closest approach
    out = []
    for a, b in ((t0, t_min), (t_min, t1)):
        fa, fb = f(a), f(b)
        if math.isfinite(fa) and math.isfinite(fb) and fa * fb <= 0:
            out.append(brentq(f, a, b, xtol=1e-14, rtol=1e-14))
    return out or [t_min]


def _refine(t0, t1, branch, goal, d, gravity, k, f0, f1):
    if f0 == 0:
        return t0
    if f1 == 0:
        return t1
    try:
        return brentq(_phi_residual, t0, t1, args=(branch, goal, d, gravity, k, f0), xtol=1e-14, rtol=1e-14)
    except ValueError:
        return 0.5 * (t0 + t1)


def _dedupe(roots: list[FlightRoot], box: FlightBox) -> list[FlightRoot]:
    scale = np.array([np.pi, box.theta_dot_max, box.radius_max, box.flight_time_max])
    unique: list[FlightRoot] = []
    for root in roots:
        if all(np.max(np.abs((root.u - other.u) / scale)) > TOL.root_merge for other in unique):
            unique.append(root)
    unique.sort(key=lambda rt: (not rt.feasible, rt.u[3]))
    return unique

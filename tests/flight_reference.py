"""The flight inverse as it was before its speed-up: the slow reference.

Kept verbatim (only the imports changed, and the memo wrapper left out) so that ``tests/test_flight_fast.py``
can check :func:`cell.model.flight._flight_inverse` against it — the same roots, in the same order, with the
same violations — on many seeded goals and boxes, and ``tools/bench_flight.py`` can time the two side by side.
"""

from __future__ import annotations

import math

import numpy as np

from cell.model.bisection import bisect_edge
from cell.model.flight import FAST, SPEED_CAP, TWO_PI, FlightBox, FlightRoot, flight_jacobian, flight_map, goal_residual, wrap_angle
from cell.model.scalar import brentq, minimize_bounded
from cell.model.tolerances import TOL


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
    sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
    sgn = 1.0 if x >= 0 else -1.0
    q = -0.5 * (x + sgn * sq)
    with np.errstate(divide="ignore", invalid="ignore"):
        w_regular = np.where(q != 0, qc / q, np.nan)  # continuous through p_y = 0
        w_far = np.where(qa != 0, q / qa, np.nan)  # blows up as p_y → 0
    omegas = np.stack([w_regular, w_far])
    px = x + omegas * T * py
    rho2 = px**2 + py**2
    r = np.sqrt(np.where(rho2 >= d * d, rho2 - d * d, np.nan))
    psi = np.arctan2(py, px)
    theta = psi - np.arctan2(d, r)
    bad = ~(omegas > 0) | ~np.isfinite(r)
    return np.where(bad, np.nan, omegas), np.where(bad, np.nan, theta), np.where(bad, np.nan, r)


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
    T = np.linspace(box.flight_time_max / samples, box.flight_time_max, samples)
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
        edges = np.flatnonzero(np.diff(np.concatenate([[0], valid.astype(int), [0]])))
        for start, stop in zip(edges[::2], edges[1::2]):
            ends = []  # (t, ω, θ, r) where the run ends exactly, before its first and after its last sample
            for t_out, t_in in ((start - 1, start), (stop, stop - 1)):
                b = None
                # (a run cut by the speed cap ends far beyond θ̇_max: no feasible root needs that end)
                capped = 0 <= t_out < T.size and np.isfinite(omegas[branch, t_out])
                if 0 <= t_out < T.size and not (feasible_only and capped):
                    t_edge = _edge(T[t_out], T[t_in], branch, goal, d, gravity)
                    b = _branch_at(t_edge, branch, goal, d, gravity)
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
            phi = np.unwrap(th) + om * t_run
            k_lo = int(np.floor((phi.min() - goal[2]) / TWO_PI))
            k_hi = int(np.ceil((phi.max() - goal[2]) / TWO_PI))
            for k in range(k_lo, k_hi + 1):
                f = phi - goal[2] - TWO_PI * k
                crossing = np.sign(f[:-1]) * np.sign(f[1:]) <= 0
                if hopeless is not None:
                    crossing &= ~hopeless
                candidates = [
                    _refine(t_run[j], t_run[j + 1], branch, goal, d, gravity, k, f[j], f[j + 1])
                    for j in np.flatnonzero(crossing)
                ]
                # two roots inside one grid cell, or a tangency, show no sign change:
                # look closer at every near-zero local minimum of |f|
                af = np.abs(f)
                touch = np.flatnonzero((af[1:-1] <= af[:-2]) & (af[1:-1] <= af[2:]) & (af[1:-1] < 0.05)) + 1
                if hopeless is not None:
                    touch = touch[~(hopeless[touch - 1] & hopeless[touch])]
                for j in touch:
                    candidates += _close_pair(t_run[j - 1], t_run[j + 1], branch, goal, d, gravity, k, f[j])
                for t_root in candidates:
                    root = _root(t_root, branch, goal, d, gravity, box)
                    if root is not None:
                        roots.append(root)
    roots = _dedupe(roots, box)
    return [r for r in roots if r.feasible] if feasible_only else roots


def _edge(t_out, t_in, branch, goal, d, gravity, iterations=60):
    """The flight time nearest ``t_out`` at which ``branch`` is still valid (bisection)."""
    return bisect_edge(lambda t: _branch_at(t, branch, goal, d, gravity) is not None, t_out, t_in, steps=iterations)[0]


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

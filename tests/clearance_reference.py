"""The clearance sweep as it was before issue 14: one polygon pair at a time — the slow reference.

Kept verbatim (only the imports changed) so that ``tests/test_clearance_fast.py`` can check the batched
geometry of :mod:`cell.task.geometry.clearance` and :mod:`cell.task.geometry.polygons` against it, distance for distance
and body for body, on random flights.
"""

from __future__ import annotations

import numpy as np

from cell.task.geometry.clearance import FAR_M, REL_TOL, TOL_M, BROAD_SEGMENTS, Body, BodyClearance, ClearanceReport, Motion


# --------------------------------------------------------------------------- signed distance


def _outward_normals(poly: np.ndarray) -> np.ndarray:
    """Unit outward normals of a CCW polygon's edges (i → i+1), same shape as ``poly`` (..., k, 2)."""
    e = np.roll(poly, -1, axis=-2) - poly
    n = np.stack([e[..., 1], -e[..., 0]], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def signed_distance(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Signed distance between a moving convex polygon and a static one.

    Parameters
    ----------
    P : (n, k, 2) float, m — the moving polygon at n instants, counter-clockwise.
    Q : (m, 2) float, m — the static polygon, counter-clockwise.

    Returns
    -------
    (n,) float, m — the Euclidean distance when apart, minus the penetration depth when overlapping.
    """
    P = np.asarray(P, float)
    Q = np.asarray(Q, float)
    nQ = _outward_normals(Q)  # (m, 2)
    hQ = np.sum(Q * nQ, axis=1)  # (m,) edge offsets
    gap_q = (np.einsum("nkd,md->nkm", P, nQ).min(axis=1) - hQ).max(axis=1)
    nP = _outward_normals(P)  # (n, k, 2)
    hP = np.sum(P * nP, axis=2)  # (n, k)
    gap_p = (np.einsum("md,nkd->nkm", Q, nP).min(axis=2) - hP).max(axis=1)
    sat = np.maximum(gap_q, gap_p)
    # vertices of P to edges of Q
    A, E = Q, np.roll(Q, -1, axis=0) - Q
    X = P[:, :, None, :] - A  # (n, k, m, 2)
    s = np.clip(np.einsum("nkmd,md->nkm", X, E) / np.sum(E * E, axis=1), 0.0, 1.0)
    d1 = np.linalg.norm(X - s[..., None] * E, axis=-1).min(axis=(1, 2))
    # vertices of Q to edges of P
    EP = np.roll(P, -1, axis=1) - P  # (n, k, 2)
    Y = Q[None, None, :, :] - P[:, :, None, :]  # (n, k, m, 2)
    s = np.clip(np.einsum("nkmd,nkd->nkm", Y, EP) / np.sum(EP * EP, axis=2)[..., None], 0.0, 1.0)
    d2 = np.linalg.norm(Y - s[..., None] * EP[:, :, None, :], axis=-1).min(axis=(1, 2))
    return np.where(sat > 0.0, np.minimum(d1, d2), sat)


def place(piece: np.ndarray, p: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """A piece (k, 2) in the moving frame, placed at n poses: (n, k, 2)."""
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    x, y = piece[:, 0][None, :], piece[:, 1][None, :]
    return np.stack([c * x - s * y + p[:, :1], s * x + c * y + p[:, 1:]], axis=-1)


def body_distance(pieces, body: Body, motion: Motion, t) -> np.ndarray:
    """(n,) signed distance between the part (its ``pieces`` in its moving frame) and ``body`` at times t."""
    p, phi = motion.at(t)
    out = np.full(len(p), np.inf)
    for piece in pieces:
        placed = place(np.asarray(piece, float), p, phi)
        for q in body.pieces:
            out = np.minimum(out, signed_distance(placed, q))
    return out


def static_distance(pieces_a, pieces_b) -> float:
    """Signed distance between two unions of convex polygons that do not move [m]."""
    return min(float(signed_distance(np.asarray(a, float)[None], np.asarray(b, float))[0])
               for a in pieces_a for b in pieces_b)


# --------------------------------------------------------------------------- the sweep


def sweep(pieces, motion: Motion, bodies, tol: float = TOL_M, initial: int = 32, max_rounds: int = 60) -> ClearanceReport:
    """Certified clearance of the part (convex ``pieces`` (k, 2) in its moving frame, m) along ``motion``.

    Parameters
    ----------
    tol : m — the certified bound and the smallest sample agree to this
        (to 2 % of the slack for bodies farther than 50 tol beyond their requirement).
    initial : intervals the flight is cut into before refining.
    """
    pieces = tuple(np.asarray(p, float) for p in pieces)
    rho = max(float(np.linalg.norm(p, axis=1).max()) for p in pieces)
    T = float(motion.duration)
    out = []
    for body in bodies:
        t0 = min(max(float(body.after), 0.0), T)
        if t0 >= T:
            continue  # the body appears only after the flight's end
        far = _broad_bound(motion, body, t0, rho)
        if far - body.required > FAR_M:
            out.append(BodyClearance(body.name, body.kind, float(body.required), far, float("nan"), float("nan")))
            continue
        lo = np.linspace(t0, T, initial + 1)[:-1]
        hi = lo + (T - t0) / initial
        # every interval evaluated so far: its ends and the bound on it
        all_lo, all_hi, all_lb = np.empty(0), np.empty(0), np.empty(0)
        best_d, best_t = np.inf, 0.0
        for _ in range(max_rounds):
            mid = 0.5 * (lo + hi)
            d = body_distance(pieces, body, motion, mid)
            delta = 0.5 * (hi - lo) * (motion.speed_bound(lo, hi) + abs(motion.omega) * rho)
            k = int(np.argmin(d))
            if d[k] < best_d:
                best_d, best_t = float(d[k]), float(mid[k])
            all_lo, all_hi = np.concatenate([all_lo, lo]), np.concatenate([all_hi, hi])
            all_lb = np.concatenate([all_lb, d - delta])
            slack = best_d - body.required
            tol_b = max(tol, REL_TOL * slack) if slack > 50 * tol else tol
            # split every interval whose bound could still undercut the samples by more than tol_b
            open_ = all_lb < best_d - tol_b
            if not open_.any():
                break
            lo, hi = all_lo[open_], all_hi[open_]
            all_lo, all_hi, all_lb = all_lo[~open_], all_hi[~open_], all_lb[~open_]
            m = 0.5 * (lo + hi)
            lo, hi = np.concatenate([lo, m]), np.concatenate([m, hi])
        else:
            # out of rounds: the intervals still open keep their parents' (looser) bounds
            all_lb = np.concatenate([all_lb, _bounds(lo, hi, pieces, body, motion, rho)])
        certified = float(min(all_lb.min(initial=np.inf), best_d))
        out.append(BodyClearance(body.name, body.kind, float(body.required), certified, best_d, best_t))
    return ClearanceReport(tuple(out))


def _broad_bound(motion: Motion, body: Body, t0: float, rho: float) -> float:
    """A lower bound on the distance [m] between the part (within ``rho`` of its CoM) and ``body`` on [t0, duration]:
    the gap between the body's box and the boxes of the CoM's path, less ``rho``."""
    edges = np.linspace(t0, motion.duration, BROAD_SEGMENTS + 1)
    low, high = motion.boxes(edges[:-1], edges[1:])
    box = body.box
    gap = np.maximum(np.maximum(box[0] - high, low - box[1]), 0.0)  # (n, 2) per axis, 0 where they overlap
    return float(np.linalg.norm(gap, axis=1).min()) - rho


def _bounds(lo, hi, pieces, body, motion, rho) -> np.ndarray:
    mid = 0.5 * (lo + hi)
    delta = 0.5 * (hi - lo) * (motion.speed_bound(lo, hi) + abs(motion.omega) * rho)
    return body_distance(pieces, body, motion, mid) - delta


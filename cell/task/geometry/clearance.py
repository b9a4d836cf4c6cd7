"""Flight clearance: the part's shape swept along its rotating ballistic flight, against the bodies of the cell.

The part is a union of convex pieces (its outline in its u–v frame, about
its centre of mass); every body of the cell (pallet, fixture, placed part,
obstacle) is a union of convex polygons in the plane with the clearance it
requires: the job's safety margin for obstacles, none (only no contact) for
the target nest's own pocket or the part a throw mates with (see
:mod:`cell.task.geometry.scene`).

Conservative, never sampled blind. Over a time interval of half-width h
around t_c, no point of the part moves farther from where it is at t_c than

    δ = h · (max |v_CoM| on the interval + |φ̇| ρ_max)

(ρ_max: the part's farthest point from its CoM; |v_CoM| is convex in t, so
its maximum is at an end). Signed distance moves at most as far as the points
do, so ``d(t_c) − δ`` bounds the distance from below on the whole interval.
Branch and bound refines the intervals whose bound could still be the
smallest until the certified minimum and the smallest sample agree to a
tolerance. A body is clear only when its *certified* lower bound meets the
requirement, so a collision can never slip between samples.

Signed distance between convex polygons: the exact Euclidean distance when
they are apart (vertex–edge pairs both ways), minus the penetration depth
(the separating-axis overlap on the edge normals) when they overlap.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cell.model.flight import release_state

TOL_M = 5e-5  # default agreement of the certified bound and the samples [m]
REL_TOL = 0.02  # far bodies need less: tolerance grows to this fraction of their slack
FAR_M = 0.05  # broad phase: a body this far beyond its requirement from the flight's boxes is not sampled [m]
BROAD_SEGMENTS = 16  # ... boxes of the flight cut into this many pieces


@dataclass(frozen=True)
class Body:
    """A body of the cell in the plane.

    Attributes
    ----------
    name : str — what messages and ``bounded_by`` call it (``pallet_A``, ``block #1 in pallet_A[0]``).
    pieces : tuple of (k, 2) float, m — convex polygons, counter-clockwise.
    required : float, m — the clearance the flight must keep from it (0: no contact).
    kind : str — ``obstacle`` (anything but the target), ``target`` (the target nest's pallet beyond its
        mouth), ``pocket`` (the target nest within its mouth) or ``mate`` (the part the throw mates with).
    after : s — the body is there from this time after release on (the braked arm, once it has stopped).
    """

    name: str
    pieces: tuple[np.ndarray, ...]
    required: float
    kind: str = "obstacle"
    after: float = 0.0

    @cached_property
    def box(self) -> np.ndarray:
        """(2, 2) axis-aligned bounds [[x_min, y_min], [x_max, y_max]] [m]."""
        points = np.concatenate([np.asarray(p, float) for p in self.pieces])
        return np.stack([points.min(axis=0), points.max(axis=0)])


@dataclass(frozen=True)
class Motion:
    """A rigid planar motion: CoM p(t) = p0 + v0 t + ½ a t² [m], angle φ(t) = φ0 + ω t [rad], for t in [0, duration] s."""

    p0: tuple[float, float]
    v0: tuple[float, float]
    a: tuple[float, float]
    phi0: float
    omega: float
    duration: float

    @classmethod
    def flight(cls, u, d: float, gravity: float) -> Motion:
        """The free flight after a release u = (θ_t, θ̇_t, r, t_f) of a part whose CoM rides d above the arm."""
        theta, omega, radius, t_f = (float(v) for v in u)
        p, v = release_state(theta, omega, radius, d)
        return cls((float(p[0]), float(p[1])), (float(v[0]), float(v[1])), (0.0, -float(gravity)), theta, omega, t_f)

    def at(self, t) -> tuple[np.ndarray, np.ndarray]:
        """CoM positions (n, 2) [m] and angles (n,) [rad] at times t (n,) [s]."""
        t = np.asarray(t, float)[:, None]
        p = np.asarray(self.p0) + np.asarray(self.v0) * t + 0.5 * np.asarray(self.a) * t**2
        return p, self.phi0 + self.omega * t[:, 0]

    def velocity(self, t) -> np.ndarray:
        """CoM velocities (n, 2) [m/s]."""
        return np.asarray(self.v0) + np.asarray(self.a) * np.asarray(t, float)[:, None]

    def boxes(self, lo, hi) -> tuple[np.ndarray, np.ndarray]:
        """(n, 2) lower and upper corners of the CoM's path on each interval [lo, hi] (exact: x, y are at most quadratic)."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        v0, a = np.asarray(self.v0), np.asarray(self.a)
        with np.errstate(divide="ignore", invalid="ignore"):
            vertex = np.where(a != 0.0, -v0 / np.where(a != 0.0, a, 1.0), np.nan)  # where each coordinate turns
        inside = (vertex[None, :] > lo[:, None]) & (vertex[None, :] < hi[:, None])
        p_lo, _ = self.at(lo)
        p_hi, _ = self.at(hi)
        turn = np.asarray(self.p0) + v0 * vertex + 0.5 * a * vertex**2
        low = np.minimum(p_lo, p_hi)
        high = np.maximum(p_lo, p_hi)
        low = np.where(inside, np.minimum(low, turn), low)
        high = np.where(inside, np.maximum(high, turn), high)
        return low, high

    def speed_bound(self, lo, hi) -> np.ndarray:
        """(n,) the largest CoM speed on each interval [lo, hi] (|v| is convex in t: it peaks at an end)."""
        return np.maximum(np.linalg.norm(self.velocity(lo), axis=1), np.linalg.norm(self.velocity(hi), axis=1))


@dataclass(frozen=True)
class BodyClearance:
    """How close the swept part comes to one body.

    ``distance`` is certified (no instant of the flight is closer), ``sampled``
    the smallest distance actually sampled (no more than ``tol`` above it, or
    2 % of the slack for far bodies), at ``time`` s after release.
    Negative distances are penetration depths. A body the broad phase finds
    more than ``FAR_M`` beyond its requirement is not sampled: its ``distance``
    is the broad phase's bound, ``sampled`` and ``time`` are NaN.
    """

    name: str
    kind: str
    required: float
    distance: float
    sampled: float
    time: float

    @property
    def slack(self) -> float:
        """Certified distance beyond what the body requires [m]; < 0 means blocked."""
        return self.distance - self.required


@dataclass(frozen=True)
class ClearanceReport:
    """The clearance of one flight to every body, in the order given."""

    bodies: tuple[BodyClearance, ...]

    @property
    def slack(self) -> float:
        """The smallest slack [m] (+inf without bodies)."""
        return min((b.slack for b in self.bodies), default=float("inf"))

    @property
    def obstacle_slack(self) -> float:
        """The smallest slack from everything but the target (its pallet, pocket or mate) [m]: what ``clear`` maximises."""
        return min((b.slack for b in self.bodies if b.kind == "obstacle"), default=float("inf"))

    @property
    def clear(self) -> bool:
        return self.slack >= 0.0

    @property
    def bounding(self) -> BodyClearance | None:
        """The body with the smallest slack."""
        return min(self.bodies, key=lambda b: b.slack, default=None)

    @property
    def blocking(self) -> tuple[BodyClearance, ...]:
        return tuple(b for b in self.bodies if b.slack < 0.0)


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


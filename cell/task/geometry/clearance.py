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
(the separating-axis overlap on the edge normals) when they overlap. It is
computed in batches (:mod:`cell.task.geometry.polygons`): every body of a sweep runs
its branch and bound in lockstep, and a round measures every open interval
of every body in one array operation — the same numbers as the one-pair code
kept in ``tests/clearance_reference.py``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cell.model.flight import release_state

from .polygons import Polygons, signed_distances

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

    @cached_property
    def geometry(self) -> Polygons:
        """The pieces as padded arrays (edges, normals, offsets), computed once per body."""
        return Polygons.of(self.pieces)

    def padded(self, vertices: int) -> tuple[np.ndarray, ...]:
        """The fields of :attr:`geometry`, each piece padded to ``vertices`` vertices (remembered per count)."""
        memo = self.__dict__.setdefault("_padded", {})
        if vertices not in memo:
            g = self.geometry
            memo[vertices] = g.padded(vertices, g.count).fields()
        return memo[vertices]

    @cached_property
    def digest(self) -> str:
        """A digest of everything a sweep reads of the body (what its clearances are remembered by)."""
        h = hashlib.sha256(repr((self.name, self.kind, float(self.required), float(self.after))).encode())
        for p in self.pieces:
            h.update(np.ascontiguousarray(p, float).tobytes())
            h.update(b"|")
        return h.hexdigest()[:32]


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
        v_lo, v_hi = self.velocity(lo), self.velocity(hi)  # (|v| as np.linalg.norm computes it, without its overhead)
        return np.maximum(np.sqrt(v_lo[:, 0] * v_lo[:, 0] + v_lo[:, 1] * v_lo[:, 1]),
                          np.sqrt(v_hi[:, 0] * v_hi[:, 0] + v_hi[:, 1] * v_hi[:, 1]))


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
    Pn = np.roll(P, -1, axis=1)
    moving = Polygons.from_edges(P[:, None, :, 0], P[:, None, :, 1], Pn[:, None, :, 0], Pn[:, None, :, 1])  # (n, 1, k)
    return signed_distances(moving, Polygons.of([Q]).repeated(len(P)))


def place(piece: np.ndarray, p: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """A piece (k, 2) in the moving frame, placed at n poses: (n, k, 2)."""
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    x, y = piece[:, 0][None, :], piece[:, 1][None, :]
    return np.stack([c * x - s * y + p[:, :1], s * x + c * y + p[:, 1:]], axis=-1)


def body_distance(pieces, body: Body, motion: Motion, t) -> np.ndarray:
    """(n,) signed distance between the part (its ``pieces`` in its moving frame) and ``body`` at times t."""
    p, phi = motion.at(t)
    return signed_distances(Polygons.of(pieces).placed(p, phi), body.geometry.repeated(len(p)))


def static_distance(pieces_a, pieces_b) -> float:
    """Signed distance between two unions of convex polygons that do not move [m]."""
    return float(signed_distances(Polygons.of(pieces_a).repeated(1), Polygons.of(pieces_b).repeated(1))[0])


# --------------------------------------------------------------------------- the sweep


def sweep(pieces, motion: Motion, bodies, tol: float = TOL_M, initial: int = 32, max_rounds: int = 60) -> ClearanceReport:
    """Certified clearance of the part (convex ``pieces`` (k, 2) in its moving frame, m) along ``motion``.

    Parameters
    ----------
    tol : m — the certified bound and the smallest sample agree to this
        (to 2 % of the slack for bodies farther than 50 tol beyond their requirement).
    initial : intervals the flight is cut into before refining.
    """
    return LazySweep(pieces, motion, bodies, tol, initial, max_rounds).report()


@dataclass(frozen=True)
class BodyVerdict:
    """What is known of one body's clearance along one flight, in the terms of the whole sweep's report.

    ``clear``: its certified distance is at least what it requires (None: not settled yet); ``slack`` its
    certified slack [m] when known exactly (inf: the body is not there during the flight); ``at_least`` a
    value the slack cannot be below [m].
    """

    clear: bool | None
    slack: float | None = None
    at_least: float = -np.inf

    def merged(self, other: BodyVerdict | None) -> BodyVerdict:
        """What this and ``other`` (both true of the same body and flight) say together."""
        if other is None or self.slack is not None:
            return self
        if other.slack is not None:
            return other
        return BodyVerdict(self.clear if self.clear is not None else other.clear, None, max(self.at_least, other.at_least))

    def capped(self, cap: float) -> float | None:
        """``min(slack, cap)`` [m], or None when not known."""
        if self.slack is not None:
            return min(self.slack, cap)
        return cap if self.at_least >= cap else None


class FlightSweep:
    """A flight's clearance to given bodies, with what is known of some of them already (``known``).

    ``known`` (body digest → :class:`BodyVerdict`) is read and written: what a question settles is kept for
    the next flight that meets the same body (the compiler keeps one per goal and ẏ, and on disk). Every body's
    search is independent of the others', so a question needs only the bodies not settled for it; the answer
    is the one :class:`LazySweep` of all of them gives.
    """

    def __init__(self, pieces, motion: Motion, bodies, tol: float = TOL_M, known: dict | None = None):
        self.pieces, self.motion, self.bodies, self.tol = pieces, motion, tuple(bodies), tol
        self.known = {} if known is None else known
        self.capped: dict[float, float] = {}
        self._all: LazySweep | None = None

    def _ask(self, bodies) -> LazySweep:
        """A sweep of these bodies whose verdicts are written back when a question has been asked of it."""
        return LazySweep(self.pieces, self.motion, bodies, self.tol)

    def _record(self, sweep: LazySweep) -> None:
        for body, verdict in zip(sweep.bodies, sweep.verdicts()):
            self.known[body.digest] = verdict.merged(self.known.get(body.digest))

    def clear(self) -> bool:
        verdicts = [self.known.get(b.digest) for b in self.bodies]
        if any(v is not None and v.clear is False for v in verdicts):
            return False
        unsettled = [b for b, v in zip(self.bodies, verdicts) if v is None or v.clear is None]
        if not unsettled:
            return True
        sweep = self._ask(unsettled)
        clear = sweep.clear()
        self._record(sweep)
        return clear

    def obstacle_slack_capped(self, cap: float) -> float:
        if cap not in self.capped:
            best, missing = cap, []
            for b in self.bodies:
                if b.kind != "obstacle":
                    continue
                v = self.known.get(b.digest)
                value = None if v is None else v.capped(cap)
                if value is None:
                    missing.append(b)
                else:
                    best = min(best, value)
            if missing:
                sweep = self._ask(missing)
                best = min(best, sweep.obstacle_slack_capped(cap))
                self._record(sweep)
            self.capped[cap] = best
        return self.capped[cap]

    def report(self) -> ClearanceReport:
        if self._all is None:
            self._all = LazySweep(self.pieces, self.motion, self.bodies, self.tol)
            report = self._all.report()
            self._record(self._all)
            return report
        return self._all.report()


class LazySweep:
    """The sweep of one flight, run only as far as the questions asked of it need.

    :func:`sweep` runs every body's branch and bound until its certified bound and its samples agree to the
    tolerance. Most questions need less: whether the flight is clear is settled for a body as soon as a
    sample lies inside its requirement (blocked: no refinement can raise the smallest sample) or as soon as
    every bound of it lies beyond the requirement (clear: halving an interval never lowers its bound — the
    half's midpoint moves the part by at most half the parent's reach, which the half's own reach, at most
    half the parent's, covers again — so the final certified distance, the smallest bound or sample, cannot
    fall below it either). A body so settled is set aside with its search state; a later question that
    needs more (the clearance capped at some value, or the whole report) takes it up where it stopped, in
    the same order. Every answer is therefore the one the complete sweep gives, number for number.
    """

    def __init__(self, pieces, motion: Motion, bodies, tol: float = TOL_M, initial: int = 32, max_rounds: int = 60):
        pieces = tuple(np.asarray(p, float) for p in pieces)
        rho = max(float(np.linalg.norm(p, axis=1).max()) for p in pieces)
        T = float(motion.duration)
        self._out: list[BodyClearance | int] = []  # in the order given; the index of a body searched below
        self._given: list[BodyClearance | int | None] = []  # each body given: None (absent), its clearance, or its index
        searched: list[Body] = []
        starts: list[float] = []
        bodies = tuple(bodies)
        self.bodies = bodies
        first = [min(max(float(body.after), 0.0), T) for body in bodies]
        broad = _broad_bounds(motion, bodies, first, rho)
        for body, t0, far in zip(bodies, first, broad):
            if t0 >= T:
                self._given.append(None)
                continue  # the body appears only after the flight's end
            if far - body.required > FAR_M:
                self._out.append(BodyClearance(body.name, body.kind, float(body.required), far, float("nan"), float("nan")))
                self._given.append(self._out[-1])
                continue
            self._out.append(len(searched))
            self._given.append(len(searched))
            searched.append(body)
            starts.append(t0)
        self._searched = searched
        self._report: ClearanceReport | None = None
        self.capped: dict[float, float] = {}  # cap → what obstacle_slack_capped gave
        self._bb = (_BranchAndBound(Polygons.of(pieces), rho, motion, searched, starts, T, initial, tol, max_rounds)
                    if searched else None)

    def clear(self) -> bool:
        """Whether every body is clear (its certified distance at least what it requires), as :func:`sweep` says."""
        if self._bb is not None:
            bb = self._bb
            bb.advance(bb.required, stop_if_blocked=True)
            if np.any(bb.best_d < bb.required):
                return False
            done = bb.done()
            if np.any(bb.certified()[done] < bb.required[done]):
                return False
        return all(b.slack >= 0.0 for b in self._out if isinstance(b, BodyClearance))

    def obstacle_slack_capped(self, cap: float) -> float:
        """``min(report().obstacle_slack, cap)`` [m], searching each obstacle only until it is ``cap`` beyond its requirement."""
        if cap not in self.capped:
            self.capped[cap] = self._capped(cap)
        return self.capped[cap]

    def _capped(self, cap: float) -> float:
        best = cap
        for b in self._out:
            if isinstance(b, BodyClearance) and b.kind == "obstacle":
                best = min(best, b.slack)
        if self._bb is not None:
            bb = self._bb
            obstacle = np.array([b.kind == "obstacle" for b in self._searched])
            bb.advance(np.where(obstacle, bb.required + cap, -np.inf))
            done = bb.done() & obstacle
            if done.any():
                best = min(best, float((bb.certified() - bb.required)[done].min()))
        return best

    def verdicts(self) -> list[BodyVerdict]:
        """What is known so far of each body given (in order), as exactly as the whole sweep would say it."""
        out = []
        bb = self._bb
        if bb is not None:
            done, certified, bound = bb.done(), bb.certified(), bb.bounds()
        for g in self._given:
            if g is None:
                out.append(BodyVerdict(True, np.inf))  # not there during the flight: in no report
            elif isinstance(g, BodyClearance):
                out.append(BodyVerdict(g.slack >= 0.0, g.slack))
            elif done[g]:
                slack = float(certified[g] - bb.required[g])
                out.append(BodyVerdict(slack >= 0.0, slack))
            else:
                at_least = float(bound[g] - bb.required[g]) - 1e-12  # (the rounding margin of ``advance``)
                clear = False if bb.best_d[g] < bb.required[g] else (True if at_least >= 0.0 else None)
                out.append(BodyVerdict(clear, None, at_least))
        return out

    def report(self) -> ClearanceReport:
        """Every body's clearance: the whole sweep."""
        if self._report is None:
            if self._bb is not None:
                self._bb.advance(np.full(len(self._searched), np.inf))
                found = self._bb.result()
                self._out = [found[o] if isinstance(o, int) else o for o in self._out]
            self._report = ClearanceReport(tuple(self._out))
        return self._report


class _BranchAndBound:
    """The branch and bound over time (see the module docstring) of every searched body at once.

    Each body keeps, in the order the one-body search keeps them, the intervals it has closed (their ends
    and lower bounds) and those still open. A round evaluates the open intervals of every body in one
    batched distance call; then each body, in arrays segmented by body, takes its smallest sample, closes
    the intervals whose bound cannot undercut it by more than its tolerance, and halves the others — the
    same decisions, in the same order, as a search of that body alone.

    :meth:`advance` runs rounds until every body is done, out of rounds, or *set aside*: a body whose every
    bound (of its closed intervals, and the parents' of its open ones) has reached its ``stop_above``
    leaves the rounds with its open intervals; a later call with a higher ``stop_above`` takes it up again
    (see :class:`LazySweep`).
    """

    def __init__(self, part: Polygons, rho: float, motion: Motion, bodies, starts, T: float, initial: int, tol: float,
                 max_rounds: int = 60):
        self.part, self.rho, self.motion, self.tol = part, rho, motion, tol
        self.table = _Pieces(bodies)
        self.bodies = bodies
        self.required = np.array([float(b.required) for b in bodies])
        n = len(bodies)
        self.best_d, self.best_t = np.full(n, np.inf), np.zeros(n)
        self.spin = abs(motion.omega) * rho
        self.max_rounds = max_rounds
        self.rounds = np.zeros(n, int)  # rounds each body has been through
        # open intervals, grouped by body (each body's in its own order)
        lo = [np.linspace(t0, T, initial + 1)[:-1] for t0 in starts]
        self.lo = np.concatenate(lo)
        self.hi = np.concatenate([v + (T - t0) / initial for v, t0 in zip(lo, starts)])
        self.body = np.repeat(np.arange(n), initial)
        self.up = np.full(self.lo.size, np.inf)  # an upper bound on each open interval's distance (from its parent)
        self.plb = np.full(self.lo.size, -np.inf)  # a lower bound on it (its parent's bound: halving never lowers one)
        # closed intervals: ends, distance at the midpoint, how far it can move, bound, owner (grouped by body, in order)
        self.c_lo, self.c_hi, self.c_d, self.c_delta, self.c_lb = (np.empty(0) for _ in range(5))
        self.c_body = np.empty(0, int)
        self.unresolved_lb, self.unresolved_body = np.empty(0), np.empty(0, int)
        self.aside: dict[int, tuple[np.ndarray, ...]] = {}  # body → its open intervals (lo, hi, up, plb), set aside

    def advance(self, stop_above: np.ndarray, stop_if_blocked: bool = False) -> None:
        """Run rounds until no body is left in them (see the class docstring).

        ``stop_above`` (bodies,) m: a body leaves the rounds once every bound of it is at least this (+1e-12 for
        rounding; −inf: at once, inf: never). With ``stop_if_blocked`` the rounds stop as soon as some body has a
        sample inside its requirement.
        """
        threshold = np.asarray(stop_above, float) + 1e-12
        for b in [b for b in self.aside if self._bound_of(b) < threshold[b]]:  # take up again what is needed now
            self._resume(b)
        self._set_aside(threshold)
        while self.lo.size:
            if stop_if_blocked and np.any(self.best_d < self.required):
                return
            self._round()
            self._out_of_rounds()
            self._set_aside(threshold)

    def done(self) -> np.ndarray:
        """(bodies,) bool: the body's search is complete (its ``certified`` is the final one)."""
        live = np.zeros(len(self.bodies), bool)
        live[self.body] = True
        for b in self.aside:
            live[b] = True
        return ~live

    def certified(self) -> np.ndarray:
        """(bodies,) m: the smallest bound or sample of each body so far (final for the bodies that are done)."""
        lb = np.full(len(self.bodies), np.inf)
        np.minimum.at(lb, self.c_body, self.c_lb)
        np.minimum.at(lb, self.unresolved_body, self.unresolved_lb)
        return np.minimum(lb, self.best_d)

    def result(self) -> list[BodyClearance]:
        certified = self.certified()
        return [BodyClearance(b.name, b.kind, float(b.required), float(c), float(d), float(t))
                for b, c, d, t in zip(self.bodies, certified, self.best_d, self.best_t)]

    def _bounds(self) -> np.ndarray:
        """(bodies,) the smallest bound of each body's closed intervals and of its open intervals' parents."""
        lb = np.full(len(self.bodies), np.inf)
        np.minimum.at(lb, self.c_body, self.c_lb)
        np.minimum.at(lb, self.body, self.plb)
        return lb

    def bounds(self) -> np.ndarray:
        """(bodies,) m: a bound each body's final certified distance cannot fall below (bodies set aside included)."""
        lb = self._bounds()
        for b, (_, _, _, plb) in self.aside.items():
            lb[b] = min(lb[b], float(plb.min(initial=np.inf)))
        return lb

    def _bound_of(self, b: int) -> float:
        own = self.c_lb[self.c_body == b]
        return float(min(own.min(initial=np.inf), self.aside[b][3].min(initial=np.inf)))

    def _set_aside(self, threshold: np.ndarray) -> None:
        if not self.lo.size:
            return
        reached = np.zeros(len(self.bodies), bool)
        reached[self.body] = True
        reached &= self._bounds() >= threshold
        if not reached.any():
            return
        leave = reached[self.body]
        for b in np.flatnonzero(reached):
            mine = self.body == b
            self.aside[int(b)] = (self.lo[mine], self.hi[mine], self.up[mine], self.plb[mine])
        keep = ~leave
        self.lo, self.hi, self.body, self.up, self.plb = (v[keep] for v in (self.lo, self.hi, self.body, self.up, self.plb))

    def _resume(self, b: int) -> None:
        lo, hi, up, plb = self.aside.pop(b)
        order = np.argsort(np.concatenate([self.body, np.full(lo.size, b)]), kind="stable")  # keep bodies contiguous
        self.lo, self.hi, self.up, self.plb = (np.concatenate([a, v])[order] for a, v in (
            (self.lo, lo), (self.hi, hi), (self.up, up), (self.plb, plb)))
        self.body = np.concatenate([self.body, np.full(lo.size, b)])[order]

    def _out_of_rounds(self) -> None:
        """Bodies through ``max_rounds`` rounds keep their open intervals' (looser) bounds, as :func:`sweep` always has."""
        if not self.lo.size:
            return
        spent = self.rounds[self.body] >= self.max_rounds
        if not spent.any():
            return
        d, delta = _evaluate(self.part, self.rho, self.table, self.motion, self.spin, self.lo[spent], self.hi[spent],
                             self.body[spent], self.up[spent])
        self.unresolved_lb = np.concatenate([self.unresolved_lb, d - delta])
        self.unresolved_body = np.concatenate([self.unresolved_body, self.body[spent]])
        keep = ~spent
        self.lo, self.hi, self.body, self.up, self.plb = (v[keep] for v in (self.lo, self.hi, self.body, self.up, self.plb))

    def _round(self) -> None:
        d, delta = self._evaluate()
        lo, hi, body = self.lo, self.hi, self.body
        # each body's smallest sample this round (its first, on ties) improves its best if smaller
        seg = np.flatnonzero(np.concatenate(([True], body[1:] != body[:-1])))
        owners = body[seg]
        self.rounds[owners] += 1
        smallest = np.minimum.reduceat(d, seg)
        # the first interval of each body that attains its smallest (segments are contiguous and in order)
        which = np.repeat(np.arange(seg.size), np.diff(np.append(seg, d.size)))
        at_min = np.flatnonzero(d == smallest[which])
        first = at_min[np.concatenate(([True], which[at_min][1:] != which[at_min][:-1]))]
        better = smallest < self.best_d[owners]
        self.best_d[owners[better]] = smallest[better]
        self.best_t[owners[better]] = 0.5 * (lo[first[better]] + hi[first[better]])
        # every interval of the live bodies, closed ones first, then this round's (stable: each body's own order)
        live = np.zeros(len(self.bodies), bool)
        live[owners] = True
        keep = ~live[self.c_body]  # the closed intervals of bodies not in this round stay as they are
        order = np.argsort(np.concatenate([self.c_body[~keep], body]), kind="stable")
        a_lo, a_hi, a_d, a_delta, a_lb, a_body = (np.concatenate([c[~keep], v])[order] for c, v in (
            (self.c_lo, lo), (self.c_hi, hi), (self.c_d, d), (self.c_delta, delta), (self.c_lb, d - delta),
            (self.c_body, body)))
        slack = self.best_d - self.required
        tol_b = np.where(slack > 50 * self.tol, np.maximum(self.tol, REL_TOL * slack), self.tol)
        # split every interval whose bound could still undercut the samples by more than tol_b (a body not yet
        # sampled, set aside at once, has inf − inf here: it is not in this round)
        with np.errstate(invalid="ignore"):
            open_ = a_lb < (self.best_d - tol_b)[a_body]
        closed = ~open_
        self.c_lo, self.c_hi, self.c_d, self.c_delta, self.c_lb, self.c_body = (
            np.concatenate([c[keep], a[closed]]) for c, a in (
                (self.c_lo, a_lo), (self.c_hi, a_hi), (self.c_d, a_d), (self.c_delta, a_delta), (self.c_lb, a_lb),
                (self.c_body, a_body)))
        o_lo, o_hi, o_body = a_lo[open_], a_hi[open_], a_body[open_]
        # a half's midpoint lies within its parent's interval: its distance is at most the parent's plus how far
        # the part can move on the parent (the same bound as below, the other way)
        o_up = a_d[open_] + a_delta[open_]
        o_plb = a_lb[open_]
        m = 0.5 * (o_lo + o_hi)
        order = np.argsort(np.concatenate([o_body, o_body]), kind="stable")  # each body: its left halves, then its right
        self.lo, self.hi, self.body, self.up, self.plb = (np.concatenate(v)[order] for v in (
            (o_lo, m), (m, o_hi), (o_body, o_body), (o_up, o_up), (o_plb, o_plb)))

    def _evaluate(self):
        return _evaluate(self.part, self.rho, self.table, self.motion, self.spin, self.lo, self.hi, self.body, self.up)


class _Pieces:
    """Every piece of the bodies a sweep searches, in one flat table: (pieces, 1, m) arrays, boxes, owners."""

    def __init__(self, bodies):
        geoms = [b.geometry for b in bodies]
        m = max(g.vertices for g in geoms)
        flat = [b.padded(m) for b in bodies]  # more vertices (repeats), never more pieces
        self.poly = Polygons(*(np.concatenate(f)[:, None, :] for f in zip(*flat)))
        self.count = np.array([g.count for g in geoms])
        self.first = np.concatenate([[0], np.cumsum(self.count)[:-1]])
        x, y = self.poly.x[:, 0], self.poly.y[:, 0]
        self.lo = np.stack([x.min(axis=1), y.min(axis=1)], axis=1)  # (pieces, 2) box corners [m]
        self.hi = np.stack([x.max(axis=1), y.max(axis=1)], axis=1)
        self.inner = np.stack([x.mean(axis=1), y.mean(axis=1)], axis=1)  # (pieces, 2) a point inside each [m]


def _evaluate(part: Polygons, rho: float, table: _Pieces, motion: Motion, spin: float, lo, hi, slot, up):
    """Distances at the midpoints of intervals [lo, hi] (n,) of bodies ``slot`` (n,), and how far the part can move on each.

    A body's distance is the smallest over its pieces; ``up`` (n,) bounds it from above (the parent
    interval's distance plus how far the part moves on it; inf for none), and so does, for each piece, the
    distance from the CoM to a point inside it plus ρ_max. A piece whose box lies farther than the smaller
    bound plus ρ_max from the part's CoM cannot be the nearest (the part lies within ρ_max of its CoM):
    leaving it out changes no distance, and most pieces of most bodies are left out.
    """
    mid = 0.5 * (lo + hi)
    p, phi = motion.at(mid)
    # every (instant, piece of its body) pair, and a lower bound on the distance of each from its box
    count = table.count[slot]
    inst = np.repeat(np.arange(slot.size), count)
    piece = np.arange(inst.size) - np.repeat(np.cumsum(count) - count, count) + np.repeat(table.first[slot], count)
    gap = np.maximum(np.maximum(table.lo[piece] - p[inst], p[inst] - table.hi[piece]), 0.0)
    bound = np.sqrt(gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1]) - rho
    inner = table.inner[piece] - p[inst]
    ceiling = up.copy()
    np.minimum.at(ceiling, inst, np.sqrt(inner[:, 0] * inner[:, 0] + inner[:, 1] * inner[:, 1]) + rho)
    near = (bound <= 0.0) | (bound < ceiling[inst] + 1e-12)  # (a margin for the rounding of both bounds)
    if not near.all():
        lost = np.bincount(inst[near], minlength=slot.size) == 0  # (cannot happen but through rounding: keep all)
        near |= lost[inst]
    near = np.flatnonzero(near)
    d = np.full(slot.size, np.inf)
    np.minimum.at(d, inst[near], signed_distances(part.placed(p[inst[near]], phi[inst[near]]), table.poly.take(piece[near])))
    return d, 0.5 * (hi - lo) * (motion.speed_bound(lo, hi) + spin)


def _broad_bounds(motion: Motion, bodies, starts, rho: float) -> list[float]:
    """For each body, a lower bound on the distance [m] between the part (within ``rho`` of its CoM) and the body on
    [its start, duration]: the gap between the body's box and the boxes of the CoM's path, less ``rho``."""
    out = [np.inf] * len(bodies)
    for t0 in sorted(set(starts)):
        if t0 >= motion.duration:
            continue
        edges = np.linspace(t0, motion.duration, BROAD_SEGMENTS + 1)
        low, high = motion.boxes(edges[:-1], edges[1:])  # (s, 2)
        which = [i for i, t in enumerate(starts) if t == t0]
        box = np.stack([bodies[i].box for i in which])[:, :, None, :]  # (b, 2, 1, 2)
        gap = np.maximum(np.maximum(box[:, 0] - high, low - box[:, 1]), 0.0)  # (b, s, 2) per axis, 0 where they overlap
        far = np.sqrt(gap[..., 0] * gap[..., 0] + gap[..., 1] * gap[..., 1]).min(axis=1) - rho
        for i, f in zip(which, far):
            out[i] = float(f)
    return out

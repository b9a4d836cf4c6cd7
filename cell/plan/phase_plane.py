"""The phase-plane program: margin maximisation for a rest-to-release motion as a conic program.

With θ as the path coordinate, b(θ) = θ̇² and a(θ) = θ̈ = ½ db/dθ, every row
of :mod:`cell.model.constraints` is linear in (a, b) at a fixed θ except
through |θ̇| = √b (viscous friction, the torque–speed curve, the θ̇ limit).
A motion is one or two monotone *segments*, each on a grid of cells:

- forward: from θ_turn (b = 0) up to the release θ_t (b = θ̇_t²), θ̇ ≥ 0;
- backward (optional, a wind-up): from rest at θ_0 down to θ_turn (b = 0 at
  both ends), θ̇ ≤ 0. Without it θ_turn = θ_0 and the motion starts there.

b lives on the nodes and a is constant per cell, a = Δb / (2Δθ), so each
segment is exact for piecewise-constant acceleration. Every row that can
bind for the segment's direction is imposed at both ends of every cell, with
the SQP's normalised margins d̃, its ``maxmin`` objective and tie-break, and
the grasp at rest at θ_0.

√b is replaced conservatively: where a row's slack grows with √b by a lower
bound w ≤ √b (the cone w² ≤ b), where it shrinks by the tangent upper bound
√b ≤ √b̄ + (b − b̄)/(2√b̄). The tangent points b̄ move to the solution and the
program is re-solved (a convex–concave iteration: every round is feasible
for the true problem and no worse than the last) until the exact objective
at the solution equals the conservative one to ``round_tol``. The motion
time T = Σ 2|Δθ| / (√b_j + √b_{j+1}) is bounded above through w (an SOCP),
only when the unbounded optimum is too slow for the B-spline.

The LPs go to Clarabel directly (:mod:`.phase_plane_lp`); the conic programs (a cone, the time bound) are
stated once per shape with cvxpy parameters (DPP) and cached (:mod:`.phase_plane_conic`, which alone imports
cvxpy); a solve only swaps numbers. Solver: Clarabel.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, replace

import numpy as np

from ..model import ConstraintSet, ThrowModel, throw_constraints
from ..model.forms import A, B, COS, ONE, SIN, TH, W
from .phase_plane_lp import reset as reset_lp
from .phase_plane_lp import solve_lp

DIRECT_LP = True  # LPs straight to Clarabel (:mod:`.phase_plane_lp`); False: every program through cvxpy (benchmarks)
B_FLOOR = 1e-4  # rad²/s²: tangent points below this are lifted (the bound stays valid)
MARGIN_CAP = 10.0


@dataclass(frozen=True)
class PhasePlaneOptions:
    cells: int = 100  # K of the forward segment (a wind-up gets the same)
    rounds: int = 6  # convexification rounds at most
    round_tol: float = 1e-7  # stop when exact and conservative objectives agree to this
    tie_break: float = 1e-3  # as NLPOptions.tie_break: the two planners compare number for number
    max_time_s: float | None = 1.0  # T bound; 1 s = the B-spline's n·Δt_max, so the plan can be tracked


@dataclass(frozen=True)
class Segment:
    """One monotone piece: nodes ``theta`` (k+1,) rad, ``b`` (k+1,) rad²/s², ``a`` (k,) rad/s², θ̇ = direction·√b."""

    theta: np.ndarray
    b: np.ndarray
    a: np.ndarray
    direction: int

    def durations(self) -> np.ndarray:
        w = np.sqrt(np.maximum(self.b, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(w[:-1] + w[1:] > 0, 2 * np.abs(np.diff(self.theta)) / (w[:-1] + w[1:]), np.inf)


@dataclass(frozen=True)
class PhasePlaneSolution:
    status: str  # cvxpy status
    objective: float  # s + ε Σ d̃ (−inf when infeasible)
    smallest: float  # s, the smallest normalised margin (−inf when infeasible)
    margins: np.ndarray  # (6,) normalised d̃
    segments: tuple[Segment, ...]  # in time order: [backward,] forward
    rounds: int
    solve_time_s: float  # wall time in cvxpy + Clarabel
    # the motion is too slow for the B-spline, and its time-bounded optimum was not sought (``below``): the
    # objective is only an upper bound on that optimum's
    unbounded_only: bool = False

    @property
    def ok(self) -> bool:
        return self.status in ("optimal", "optimal_inaccurate")

    @property
    def theta0(self) -> float:
        return float(self.segments[0].theta[0])

    @property
    def duration(self) -> float:
        return float(sum(seg.durations().sum() for seg in self.segments))

    def motion(self, t) -> tuple[np.ndarray, np.ndarray]:
        """θ(t), θ̇(t) of the piecewise-constant-acceleration motion (t clipped to [0, T])."""
        t = np.atleast_1d(np.asarray(t, float))
        theta, theta_dot = np.empty_like(t), np.empty_like(t)
        start = 0.0
        for k, seg in enumerate(self.segments):
            nodes = start + np.concatenate([[0.0], np.cumsum(seg.durations())])
            last = k == len(self.segments) - 1
            mask = (t >= start) & ((t < nodes[-1]) | last)
            tt = np.clip(t[mask], start, nodes[-1])
            j = np.clip(np.searchsorted(nodes, tt, side="right") - 1, 0, seg.a.size - 1)
            tau = tt - nodes[j]
            v0 = seg.direction * np.sqrt(np.maximum(seg.b[j], 0.0))
            theta[mask] = seg.theta[j] + v0 * tau + 0.5 * seg.a[j] * tau**2
            theta_dot[mask] = v0 + seg.a[j] * tau
            start = nodes[-1]
        return theta, theta_dot


# ----------------------------------------------------------------------------- the program


@dataclass(frozen=True)
class _Shape:
    """What fixes a segment's program structure (the cache key)."""

    cells: int
    groups: tuple[int, ...]  # group of each moving row
    lower_w: bool  # some row's slack grows with √b


def reset_caches() -> None:
    """Forget the compiled programs: the next solves start cold.

    A re-solve through a warm program differs from a cold one in the last bits
    (3e-16 s of release time), which a landing amplifies to ~10 µm; anything
    that must give the same result whatever its process solved before (a run,
    a compile, a sweep sample) calls this first.
    """
    conic = sys.modules.get(f"{__package__}.phase_plane_conic")
    if conic is not None:  # (imported only once a conic program was needed)
        conic.reset()
    reset_lp()


def segment_rows(cons: ConstraintSet, direction: int) -> tuple[np.ndarray, np.ndarray]:
    """(moving, constant) rows for a monotone motion in ``direction``.

    Rows that can bind only for the other sign of θ̇ are left out (implied);
    rows with no θ̈, θ̇², θ̇ term (the joint limits) have a slack fixed by the
    grid and enter as numbers.
    """
    rows = np.flatnonzero(cons.speed_side * direction >= 0)
    moving = np.any(cons.coeffs[rows][:, [A, B, W]] != 0, axis=1)
    return rows[moving], rows[~moving]


def _constant_slacks(C: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """(n, R) slack of the motion-independent terms of rows C at angles θ (n,)."""
    return (
        np.cos(theta)[:, None] * C[None, :, COS]
        + np.sin(theta)[:, None] * C[None, :, SIN]
        + theta[:, None] * C[None, :, TH]
        + C[None, :, ONE]
    )


class _SegmentData:
    """The numbers of one segment: its rows in the direction's sign convention, its grid."""

    def __init__(self, cons: ConstraintSet, theta_start: float, theta_end: float, b_end: float, cells: int, direction: int):
        self.rows, self.fixed_rows = segment_rows(cons, direction)
        C = cons.coeffs[self.rows].copy()
        C[:, W] *= direction  # θ̇ = direction · √b
        self.C = C
        self.groups = cons.groups[self.rows]
        self.theta = np.linspace(theta_start, theta_end, cells + 1)
        self.dtheta = (theta_end - theta_start) / cells
        self.b_end = b_end
        self.direction = direction
        self.shape = _Shape(cells, tuple(int(g) for g in self.groups), bool(np.any(C[:, W] > 0)))
        self.const = _constant_slacks(C, self.theta)
        self.c_wn = np.minimum(C[:, W], 0.0)
        self.fixed_slacks = _constant_slacks(cons.coeffs[self.fixed_rows], self.theta).min(axis=0)

    def numbers(self, bK: float, b_bar: np.ndarray):
        """(groups, Ca, Cb, β_end, const, SW): the program's numbers for tangent points b̄ (see :mod:`.phase_plane_lp`)."""
        # √b ≤ off + slope·b, exact at b̄; the end nodes with b = 0 need none
        root = np.sqrt(np.maximum(np.asarray(b_bar, float), B_FLOOR))
        off, slope = 0.5 * root, 0.5 / root
        off[0] = slope[0] = 0.0
        if self.b_end == 0.0:
            off[-1] = slope[-1] = 0.0
        return (self.groups, self.C[:, A] * bK / (2.0 * self.dtheta), self.C[:, B] * bK, self.b_end / bK,
                self.const + off[:, None] * self.c_wn[None, :], (slope * bK)[:, None] * self.c_wn[None, :])

    def exact_row_minima(self, b: np.ndarray) -> np.ndarray:
        """(R,) smallest exact slack of each row at both ends of every cell."""
        w = np.sqrt(np.maximum(b, 0.0))
        a = np.diff(b) / (2 * self.dtheta)
        C = self.C
        left = a[:, None] * C[None, :, A] + b[:-1, None] * C[None, :, B] + w[:-1, None] * C[None, :, W] + self.const[:-1]
        right = a[:, None] * C[None, :, A] + b[1:, None] * C[None, :, B] + w[1:, None] * C[None, :, W] + self.const[1:]
        return np.minimum(left.min(axis=0), right.min(axis=0))


def solve_phase_plane(
    model: ThrowModel, release_u, theta0: float, options: PhasePlaneOptions = PhasePlaneOptions(),
    cons: ConstraintSet | None = None, theta_turn: float | None = None, below: float = -np.inf,
) -> PhasePlaneSolution:
    """Maximise the margins of a motion from rest at θ_0 to the release (θ_t, θ̇_t).

    With ``theta_turn`` < θ_0 the motion first swings back to θ_turn (a wind-up). ``below``: a search that
    needs the optimum only where it beats this objective says so; a motion too slow for the B-spline whose
    objective is already no better is returned as it is (``unbounded_only``), since bounding its time can only
    lower the objective.
    """
    theta_t, theta_dot_t, radius, _ = (float(v) for v in release_u)
    cons = cons if cons is not None else throw_constraints(model, radius)
    sol = _solve(cons, theta_t, theta_dot_t, theta0, theta_turn, options, time_bound=False)
    if sol.ok and options.max_time_s is not None and sol.duration > options.max_time_s:
        if sol.objective <= below:
            return replace(sol, unbounded_only=True)
        # too slow for the B-spline to follow: bound the motion time (an SOCP)
        sol = _solve(cons, theta_t, theta_dot_t, theta0, theta_turn, options, time_bound=True,
                     guess=[seg.b for seg in sol.segments])
    return sol


def _solve(cons, theta_t, theta_dot_t, theta0, theta_turn, options, time_bound, guess=None) -> PhasePlaneSolution:
    K = options.cells
    bK = theta_dot_t**2
    data = []
    if theta_turn is not None and theta_turn < theta0:
        data.append(_SegmentData(cons, theta0, theta_turn, 0.0, K, -1))
    start = theta_turn if data else theta0
    data.append(_SegmentData(cons, start, theta_t, bK, K, +1))
    grasp = cons.grasp_rows
    rest = _constant_slacks(cons.coeffs[grasp], np.array([theta0]))[0]
    fixed_values = np.concatenate([rest] + [d.fixed_slacks for d in data])
    fixed_groups = tuple(int(g) for g in np.concatenate([cons.groups[grasp]] + [cons.groups[d.fixed_rows] for d in data]))
    # the common case is an LP: straight to Clarabel; a cone (w ≤ √b) or the time bound goes through cvxpy
    direct = DIRECT_LP and not time_bound and not any(d.shape.lower_w for d in data)
    if not direct:
        from .phase_plane_conic import compiled, solve_cvxpy

        prog = compiled(tuple(d.shape for d in data), fixed_groups, time_bound, options.tie_break, MARGIN_CAP)
        prog.fixed.value = fixed_values
        if time_bound:
            for scale, d in zip(prog.time_scale, data):
                scale.value = 2.0 * abs(d.dtheta) / (theta_dot_t * options.max_time_s)
    if guess is None:
        # tangent points: a constant-acceleration forward motion; a symmetric back swing
        guess = [bK * np.sin(np.linspace(0, np.pi, K + 1)) ** 2 * 0.25 if d.direction < 0 else bK * np.linspace(0, 1, K + 1) for d in data]
    b_bar = [np.asarray(g, float) for g in guess]
    best, total, status = None, 0.0, "not_solved"
    last = -np.inf
    for rnd in range(1, options.rounds + 1):
        t0 = time.perf_counter()  # wall time: Clarabel's own solve_time re-counts its first setup
        if direct:
            lp = solve_lp([d.numbers(bK, bb) for d, bb in zip(data, b_bar)], fixed_values, fixed_groups,
                          options.tie_break, MARGIN_CAP)
            status, value, smallest, margins, betas = lp.status, lp.value, lp.s, lp.margins, lp.betas
        else:
            status, value, smallest, margins, betas = solve_cvxpy(prog, data, bK, b_bar)
        total += time.perf_counter() - t0
        if status not in ("optimal", "optimal_inaccurate"):
            break
        b_sol = [bK * np.clip(np.asarray(beta, float), 0.0, None) for beta in betas]
        segments = tuple(Segment(d.theta, b, np.diff(b) / (2 * d.dtheta), d.direction) for d, b in zip(data, b_sol))
        best = PhasePlaneSolution(status, value, smallest, margins, segments, rnd, total)
        # tangents taken at b̄: when the exact objective at the solution equals the
        # conservative one, another round cannot change anything
        exact = _exact_objective(data, b_sol, fixed_values, fixed_groups, options.tie_break)
        if abs(exact - value) < options.round_tol or value - last < options.round_tol:
            break
        last = value
        b_bar = b_sol
    if best is None:
        empty = tuple(Segment(d.theta, np.zeros(K + 1), np.zeros(K), d.direction) for d in data)
        return PhasePlaneSolution(status, -np.inf, -np.inf, np.full(6, -np.inf), empty, 0, total)
    return best


def _exact_objective(data, b_sol, fixed_values, fixed_groups, tie_break) -> float:
    """The objective with every margin evaluated exactly (θ̇ = ±√b) at the solution."""
    m = np.full(6, MARGIN_CAP)
    np.minimum.at(m, np.asarray(fixed_groups, int), fixed_values)
    for d, b in zip(data, b_sol):
        np.minimum.at(m, d.groups, d.exact_row_minima(b))
    return float(m.min() + tie_break * m.sum())

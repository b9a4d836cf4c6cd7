"""Rest-to-rest motions of the arm, time-optimal within its limits: the carry (part on the arm) and the return (empty).

A production cycle moves the arm between throws: from the conveyor's load
pose to the throw's start angle θ_0 with the part on the plate (the *carry*,
under the same dynamic grasp as the throw: N > 0, M_A < 0, M_B > 0), and
after the braking back to the load pose without it (the *return*). Both are
the phase-plane program of :mod:`.phase_plane` on one monotone segment with
a second rest condition (b = θ̇² = 0 at both ends), with another objective:
instead of the largest margins, the shortest time with every row keeping a
floor of slack —

    maximise  Σ_j β_j        (β = b / θ̇_max²: the fastest profile the rows allow)
    s.t.      β_0 = β_K = 0,  every row at both ends of every cell ≥ its floor,  β ≥ 0.

For rows of the form L(θ, b) ≤ θ̈ ≤ U(θ, b) the pointwise largest feasible
b(θ) is the time-optimal profile (the classical TOPP result), and Σ β picks
it out of the LP's feasible set; the motion time T = Σ 2|Δθ| / (√b_j + √b_{j+1})
is then computed exactly. √b enters as in the margin program: the tangent
upper bound where a row's slack shrinks with |θ̇| (rounds move the tangents to
the solution); where it grows, the chord √b ≥ b / θ̇_max (valid below the speed
limit, which the θ̇ rows keep) instead of a cone, so every round is an LP
(Clarabel, directly). Each round is feasible for the exact rows, and the
previous solution stays feasible in the next, so Σ β never decreases.

Floors: the torque keeps ``torque_headroom`` of τ_max below ξ(|θ̇|) (room for
the PD to correct tracking errors: the plant's friction is larger than the
model's), the grasp rows ``grasp_floor`` — at most half the smallest slack
the part has at rest anywhere on the path, so that the arm at rest is always
feasible. The result is checked on a dense grid (every row, ``DENSE_PER_CELL``
instants in every cell) like a throw's plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
from scipy import sparse

from ..model import GROUPS, ConstraintSet, ThrowModel
from ..model.arm import ArmModel
from ..model.constraints import arm_constraints, carry_constraints
from ..model.forms import W, features
from ..model.tolerances import TOL
from .phase_plane import Segment, _constant_slacks, _SegmentData
from .phase_plane_lp import STATUS
from .result import ConstraintReport

DENSE_PER_CELL = 8  # instants per cell of the dense check (≥ 1600 over a motion)
TORQUE_GROUP, SPEED_GROUP = GROUPS.index("tau"), GROUPS.index("theta_dot")


@dataclass(frozen=True)
class RestToRestOptions:
    """``cells``: K of the grid; ``rounds``: tangent rounds at most; floors as normalised slacks (see the module)."""

    cells: int = 200
    rounds: int = 8
    round_tol: float = 1e-9  # stop when Σβ grows by less than this (relative)
    grasp_floor: float = 0.2
    torque_headroom: float = 0.1
    # rows dropped where the part at rest cannot keep them: below θ ≈ −50° (μ = 1.2) no friction holds the part
    # from sliding onto the outer stopper, and it rests there, against the stopper, as the paper's model has it
    optional: tuple[str, ...] = ("slip",)
    # of the friction's slack at rest, the carry keeps this much (at 0.5 the compliant contact let the block creep
    # 0.5–0.8 mm down the plate while carried at −30…−44°)
    slip_share: float = 0.8


@dataclass(frozen=True, eq=False)
class RestToRest:
    """A planned rest-to-rest motion θ_start → θ_end (piecewise-constant acceleration in θ).

    Attributes
    ----------
    theta_start, theta_end : rad.
    segment : the phase-plane profile (None for no motion).
    duration : s — the motion time T.
    floors : (k,) normalised slack each row of the constraint set was held to (−inf: an optional row dropped).
    reports : every kept row at its tightest instant on the dense check.
    margins : (6,) smallest normalised slack per group on the dense check (+inf: no such rows).
    status : the LP's status (cvxpy's names); ``feasible``: solved, and every row ≥ 0 on the dense check.
    reason : why not (None when feasible).
    feedforward : (7,) the nominal torque's form τ = feedforward · f(θ, θ̇, θ̈) for this motion's load.
    """

    theta_start: float
    theta_end: float
    segment: Segment | None
    duration: float
    floors: np.ndarray
    margins: np.ndarray
    reports: tuple[ConstraintReport, ...]
    status: str
    feasible: bool
    reason: str | None
    feedforward: np.ndarray

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """θ, θ̇, θ̈ at motion times t [s] (before 0 at rest at the start, after T at rest at the end)."""
        t = np.atleast_1d(np.asarray(t, float))
        if self.segment is None or self.duration <= 0:
            return np.full(t.shape, self.theta_end), np.zeros(t.shape), np.zeros(t.shape)
        seg = self.segment
        nodes = np.concatenate([[0.0], np.cumsum(seg.durations())])
        tc = np.clip(t, 0.0, self.duration)
        j = np.clip(np.searchsorted(nodes, tc, side="right") - 1, 0, seg.a.size - 1)
        tau = tc - nodes[j]
        v0 = seg.direction * np.sqrt(np.maximum(seg.b[j], 0.0))
        a = seg.a[j]
        theta = seg.theta[j] + v0 * tau + 0.5 * a * tau**2
        theta_dot = v0 + a * tau
        inside = (t >= 0.0) & (t < self.duration)
        theta = np.where(t >= self.duration, self.theta_end, np.where(t < 0.0, self.theta_start, theta))
        return theta, np.where(inside, theta_dot, 0.0), np.where(inside, a, 0.0)

    def torque(self, t) -> np.ndarray:
        """The nominal joint torque [N m] at motion times t."""
        return features(*self.evaluate(t)) @ self.feedforward


def plan_carry(model: ThrowModel, radius: float, theta_start: float, theta_end: float,
               options: RestToRestOptions = RestToRestOptions()) -> RestToRest:
    """The fastest motion from rest at θ_start to rest at θ_end with the part on the plate at ``radius`` [m]."""
    return plan_rest_to_rest(carry_constraints(model, radius), model.torque_form(radius), theta_start, theta_end, options)


def plan_return(arm: ArmModel, gravity: float, theta_start: float, theta_end: float,
                options: RestToRestOptions = RestToRestOptions()) -> RestToRest:
    """The fastest motion of the empty arm from rest at θ_start to rest at θ_end."""
    from ..model.arm import torque_form

    return plan_rest_to_rest(arm_constraints(arm, gravity), torque_form(arm, 0.0, 0.0, 0.0, 0.0, gravity),
                             theta_start, theta_end, options)


def plan_rest_to_rest(cons: ConstraintSet, feedforward: np.ndarray, theta_start: float, theta_end: float,
                      options: RestToRestOptions = RestToRestOptions()) -> RestToRest:
    """The time-optimal rest-to-rest motion under the rows ``cons`` with the module's floors."""
    theta_start, theta_end = float(theta_start), float(theta_end)
    ff = np.asarray(feedforward, float)
    floors = _floors(cons, theta_start, theta_end, options)
    if floors is None:
        return _failed(cons, theta_start, theta_end, ff, "infeasible",
                       "the part does not rest stably on the arm somewhere between the two angles")
    if abs(theta_end - theta_start) < 1e-12:
        motion = RestToRest(theta_start, theta_end, None, 0.0, floors, np.full(6, np.inf), (), "optimal", True, None, ff)
        return _checked(cons, motion)
    direction = 1 if theta_end > theta_start else -1
    data = _SegmentData(cons, theta_start, theta_end, 0.0, options.cells, direction)
    fixed = data.fixed_slacks  # the joint limits along the path: no motion changes them
    if np.any(fixed < 0):
        bad = cons.names[int(data.fixed_rows[int(np.argmin(fixed))])]
        return _failed(cons, theta_start, theta_end, ff, "infeasible", f"the path leaves the joint range ({bad})")
    w_max = float(cons.scales[SPEED_GROUP])  # θ̇_max: the speed rows are normalised by it
    bS = w_max**2
    K = options.cells
    b_bar = bS * 0.25 * np.sin(np.linspace(0.0, np.pi, K + 1)) ** 2  # a first guess of the profile
    best, best_sum, status = None, -np.inf, "not_solved"
    for _ in range(options.rounds):
        status, beta = _solve(data, floors, bS, b_bar, w_max)
        if beta is None:
            break
        total = float(beta.sum())
        b = bS * np.clip(beta, 0.0, None)
        b[0] = b[-1] = 0.0
        improved = total - best_sum
        if best is None or improved > 0:
            best, best_sum = b, total
        if improved <= options.round_tol * max(abs(total), 1.0):
            break
        b_bar = b
    if best is None:
        return _failed(cons, theta_start, theta_end, ff, status, f"the rest-to-rest program was not solved ({status})")
    seg = Segment(data.theta, best, np.diff(best) / (2 * data.dtheta), direction)  # a = ½ db/dθ = θ̈
    motion = RestToRest(theta_start, theta_end, seg, float(seg.durations().sum()), floors, np.full(6, np.inf), (),
                        status, True, None, ff)
    return _checked(cons, motion)


def _floors(cons: ConstraintSet, theta_start: float, theta_end: float, options: RestToRestOptions) -> np.ndarray | None:
    """(k,) the normalised floor of each row; None when the part cannot rest somewhere on the path."""
    floors = np.where(cons.groups == TORQUE_GROUP, options.torque_headroom, 0.0)
    grasp = cons.grasp_rows
    if grasp.size:
        path = np.linspace(theta_start, theta_end, 201)
        rest = _constant_slacks(cons.coeffs[grasp], path).min(axis=0)  # each grasp row at rest along the path
        optional = np.isin(np.asarray(cons.names)[grasp], options.optional)
        if np.any((rest <= 0) & ~optional):
            return None
        share = np.where(optional, options.slip_share, 0.5)
        floors[grasp] = np.where(rest > 0, np.minimum(options.grasp_floor, share * rest), -np.inf)
    return floors


def _solve(data: _SegmentData, floors: np.ndarray, bS: float, b_bar: np.ndarray, w_max: float):
    """One LP round: (status, β (K+1,) or None)."""
    groups, ca, cb, _, const, sw = data.numbers(bS, b_bar)
    # rows whose slack grows with |θ̇|: the chord √b ≥ b / θ̇_max (b ≤ θ̇_max² on every feasible profile)
    cb = cb + np.maximum(data.C[:, W], 0.0) * bS / w_max
    floor = np.where(np.isfinite(floors[data.rows]), floors[data.rows], -1e6)  # a dropped row: never binding
    K, R = sw.shape[0] - 1, len(groups)
    j = np.repeat(np.arange(K), R)
    q = np.tile(np.arange(R), K)
    # left end of cell j: (cb + sw_j − ca) β_j + ca β_{j+1} ≥ floor − const_j;  right end: −ca β_j + (ca + cb + sw_{j+1}) β_{j+1} ≥ …
    left_j = (cb[q] + sw[j, q] - ca[q])
    left_k = ca[q]
    right_j = -ca[q]
    right_k = ca[q] + cb[q] + sw[j + 1, q]
    n_ineq = 2 * K * R
    rows = np.concatenate([np.arange(K * R), np.arange(K * R), K * R + np.arange(K * R), K * R + np.arange(K * R)])
    cols = np.concatenate([j, j + 1, j, j + 1])
    vals = -np.concatenate([left_j, left_k, right_j, right_k])  # Ax + s = b, s ≥ 0: −(row) ≤ const − floor
    rhs = np.concatenate([const[j, q] - floor[q], const[j + 1, q] - floor[q]])
    # zero cone: β_0 = β_K = 0; nonnegative: the rows, then β ≥ 0
    A = sparse.vstack([
        sparse.csc_matrix(([1.0, 1.0], ([0, 1], [0, K])), shape=(2, K + 1)),
        sparse.csc_matrix((vals, (rows, cols)), shape=(n_ineq, K + 1)),
        -sparse.identity(K + 1, format="csc"),
    ]).tocsc()
    b = np.concatenate([[0.0, 0.0], rhs, np.zeros(K + 1)])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(sparse.csc_matrix((K + 1, K + 1)), -np.ones(K + 1), A, b,
                                    [clarabel.ZeroConeT(2), clarabel.NonnegativeConeT(n_ineq + K + 1)], settings)
    sol = solver.solve()
    status = STATUS.get(str(sol.status), "solver_error")
    if status not in ("optimal", "optimal_inaccurate"):
        return status, None
    return status, np.asarray(sol.x, float)


def _failed(cons, theta_start, theta_end, ff, status: str, reason: str) -> RestToRest:
    return RestToRest(theta_start, theta_end, None, float("inf"), np.zeros(cons.groups.size), np.full(6, -np.inf), (), status, False,
                      reason, ff)


def dense_samples(motion: RestToRest) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, θ, θ̇, θ̈) on the dense grid: ``DENSE_PER_CELL`` instants in every cell, both sides of every node."""
    if motion.segment is None:
        return np.zeros(1), np.full(1, motion.theta_end), np.zeros(1), np.zeros(1)
    seg = motion.segment
    nodes = np.concatenate([[0.0], np.cumsum(seg.durations())])
    s = np.linspace(0.0, 1.0, DENSE_PER_CELL + 1)
    t = (nodes[:-1, None] + np.diff(nodes)[:, None] * s[None, :])  # (K, m): each cell with both its ends
    cell = np.broadcast_to(np.arange(seg.a.size)[:, None], t.shape)
    tau = t - nodes[:-1, None]
    v0 = seg.direction * np.sqrt(np.maximum(seg.b[:-1], 0.0))[:, None]
    a = seg.a[cell]
    theta = seg.theta[:-1, None] + v0 * tau + 0.5 * a * tau**2
    return t.ravel(), theta.ravel(), (v0 + a * tau).ravel(), a.ravel()


def _checked(cons: ConstraintSet, motion: RestToRest) -> RestToRest:
    """The motion with every row evaluated densely (the acceleration of each cell on both sides of its nodes)."""
    t, theta, theta_dot, theta_ddot = dense_samples(motion)
    slacks = cons.slacks(theta, theta_dot, theta_ddot)
    lowest = slacks.argmin(axis=0)
    values = slacks[lowest, np.arange(slacks.shape[1])]
    kept = np.isfinite(motion.floors) if motion.floors.size == values.size else np.ones(values.size, bool)
    reports = tuple(ConstraintReport(name, GROUPS[g], float(v * cons.scales[g]), float(v), float(t[i]))
                    for name, g, v, i, k in zip(cons.names, cons.groups, values, lowest, kept) if k)
    margins = np.full(len(GROUPS), np.inf)
    np.minimum.at(margins, cons.groups[kept], values[kept])
    feasible = motion.feasible and bool(np.all(margins >= TOL.feasible_margin))
    reason = motion.reason
    if motion.feasible and not feasible:
        worst = min(reports, key=lambda r: r.normalised)
        reason = f"the planned motion breaks {worst.describe()}"
    return RestToRest(motion.theta_start, motion.theta_end, motion.segment, motion.duration, motion.floors, margins,
                      reports, motion.status, feasible, reason, motion.feedforward)

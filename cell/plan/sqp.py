"""The paper's planner: uniform cubic B-spline, SLSQP, seeded random multi-start.

For every release u in the feasible box that reaches the goal (the flight
inverse may give several), ``starts`` random motions are optimised with
SLSQP on the NLP of :mod:`cell.plan.nlp` (constraints at the knots, analytic
gradients). Each converged solution is verified on a dense grid; beyond the
paper, a solution that violates a constraint between knots gets those
instants added as constraint points and is re-solved (up to ``refine_rounds``
times). The best dense-feasible solution wins.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..model import GROUPS, ThrowModel, bspline
from ..model.flight import goal_residual
from .nlp import NLPOptions, ThrowNLP, distinct_sorted
from .result import PlanFailure, PlanResult, PlanStatus, Release, SolverStats, StartRecord, Trajectory
from .reasons import unreachable_reason
from .slsqp import minimize_slsqp
from .verify import DENSE_PER_SEGMENT, Verification, verify


SLSQP_LINESEARCH_STALL = 8  # scipy's SLSQP exit mode for a failed line search


@dataclass(frozen=True)
class SQPOptions:
    nlp: NLPOptions = field(default_factory=NLPOptions)
    starts: int = 16
    seed: int = 0
    max_iter: int = 300
    ftol: float = 1e-10
    refine_rounds: int = 3  # 0 = the paper's knots-only problem
    refine_slack: float = 1e-4  # re-solve when a dense slack undercuts its margin by more than this


@dataclass
class SQPSolution:
    """One start's outcome: the point, its NLP (with any added constraint points), the dense check."""

    x: np.ndarray
    nlp: ThrowNLP
    check: Verification
    objective: float
    converged: bool
    iterations: int


def solve_once(nlp: ThrowNLP, x0: np.ndarray, options: SQPOptions):
    """One SLSQP solve; returns (x, converged, iterations, message)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = minimize_slsqp(nlp.objective, x0, nlp.bounds(), nlp.eq, nlp.eq_jac, nlp.ineq, nlp.ineq_jac,
                             maxiter=options.max_iter, ftol=options.ftol)
    ok = bool(np.all(np.isfinite(res.x))) and (
        bool(res.success)
        # "Positive directional derivative for linesearch": SLSQP stalls at a
        # point it cannot improve in floating point; accept it when it is feasible
        or (res.status == SLSQP_LINESEARCH_STALL and _nlp_feasible(nlp, res.x))
    )
    return res.x, ok, int(res.nit), str(res.message)


def _nlp_feasible(nlp: ThrowNLP, x, tol: float = 1e-8) -> bool:
    return bool(np.max(np.abs(nlp.eq(x))) <= tol and np.min(nlp.ineq(x)) >= -tol)


def trajectory_of(nlp: ThrowNLP, x) -> Trajectory:
    ctrl, dt, _, _ = nlp.split(x)
    return Trajectory(np.array(ctrl), float(dt))


def solve_from(model, release_u, x0, options: SQPOptions) -> SQPSolution:
    """SLSQP from x0, then dense verification and up to ``refine_rounds`` exchange rounds."""
    nlp = ThrowNLP(model, release_u, options.nlp)
    x, converged, iterations, _ = solve_once(nlp, x0, options)
    check = verify(model, nlp.radius, trajectory_of(nlp, x))
    extra = np.array([])
    for _ in range(options.refine_rounds):
        if not converged:
            break
        _, _, m, _ = nlp.split(x)
        tau_new = _undercut_points(nlp, check, m, options.refine_slack)
        if tau_new.size == 0:
            break
        extra = np.concatenate([extra, tau_new])
        nlp = ThrowNLP(model, release_u, options.nlp, extra_tau=extra)
        x, converged, more, _ = solve_once(nlp, nlp.with_margins(*nlp.split(x)[:2]), options)
        iterations += more
        check = verify(model, nlp.radius, trajectory_of(nlp, x))
    objective = nlp.objective_value(check.margins_normalised)
    return SQPSolution(x, nlp, check, objective, converged, iterations)


def _undercut_points(nlp: ThrowNLP, check: Verification, margins, slack_tol) -> np.ndarray:
    """Grid positions τ where a dense slack falls below the NLP's margin for it."""
    tau_grid = bspline.uniform_grid(nlp.n, DENSE_PER_SEGMENT)  # the grid verify() samples
    slacks = nlp.cons.slacks(check.samples.theta, check.samples.theta_dot, check.samples.theta_ddot)
    floor = margins[nlp.cons.groups] - slack_tol
    worst = np.argmin(slacks - floor[None, :], axis=0)
    bad = slacks[worst, np.arange(slacks.shape[1])] < floor
    return distinct_sorted(tau_grid[worst[bad]])


def plan_sqp(model: ThrowModel, goal, options: SQPOptions = SQPOptions()) -> PlanResult:
    """Plan a throw to goal z = (x [m], y [m], φ [rad], ẏ [m/s]) with the paper's SQP."""
    t_start = time.perf_counter()
    goal = np.asarray(goal, float)
    objective_name = options.nlp.objective
    roots = model.releases(goal)
    usable = [r for r in roots if r.feasible]
    if not usable:
        return PlanResult(
            PlanStatus.INFEASIBLE,
            "sqp",
            objective_name,
            float("nan"),
            goal,
            reason=unreachable_reason(roots, model),
            stats=SolverStats("scipy-slsqp", solve_time_s=time.perf_counter() - t_start),
            failure=PlanFailure.OUT_OF_REACH,
        )
    rng = np.random.default_rng(options.seed)
    records: list[StartRecord] = []
    best: SQPSolution | None = None
    least_bad: SQPSolution | None = None
    for root in usable:
        base = ThrowNLP(model, root.u, options.nlp)
        for _ in range(options.starts):
            t0 = time.perf_counter()
            sol = solve_from(model, root.u, base.random_start(rng), options)
            ctrl, dt, _, _ = sol.nlp.split(sol.x)
            feasible = bool(sol.converged and sol.check.feasible and release_reproduces_goal(model, goal, root.u, sol))
            records.append(
                StartRecord(
                    sol.objective, sol.converged, feasible, float(bspline.evaluate(ctrl, dt, [0.0])[0][0]),
                    float(dt * sol.nlp.n), sol.iterations, time.perf_counter() - t0,
                )
            )
            if feasible and (best is None or sol.objective > best.objective):
                best = sol
            if sol.converged and (least_bad is None or sol.check.margins_normalised.min() > least_bad.check.margins_normalised.min()):
                least_bad = sol
    stats = SolverStats(
        "scipy-slsqp",
        starts=len(records),
        converged=sum(bool(r.converged) for r in records),
        feasible=sum(bool(r.feasible) for r in records),
        iterations=sum(r.iterations for r in records),
        solve_time_s=time.perf_counter() - t_start,
        records=tuple(records),
    )
    if best is not None:
        return plan_result(PlanStatus.OPTIMAL, model, goal, objective_name, best, stats, None)
    if least_bad is None:
        return PlanResult(
            PlanStatus.SOLVER_FAILED, "sqp", objective_name, float("nan"), goal,
            reason=f"SLSQP did not converge from any of {len(records)} starts", stats=stats, failure=PlanFailure.NOT_SOLVED,
        )
    worst = min(least_bad.check.reports, key=lambda r: r.normalised)
    reason = f"no motion keeps every constraint: best of {len(records)} starts has {worst.describe()}"
    return plan_result(PlanStatus.INFEASIBLE, model, goal, objective_name, least_bad, stats, reason,
                       failure=PlanFailure.NO_FEASIBLE_MOTION)


def release_reproduces_goal(model, goal, u, sol: SQPSolution) -> bool:
    """The spline's end state reproduces the goal through the flight model to 1e-6."""
    traj = trajectory_of(sol.nlp, sol.x)
    th, w, _ = traj.evaluate([traj.duration])
    u_plan = np.array([th[0], w[0], u[2], u[3]])
    return bool(np.max(np.abs(goal_residual(u_plan, goal, model.d, model.gravity))) < 1e-6)


def plan_result(status, model, goal, objective_name, sol: SQPSolution, stats, reason, method="sqp", **extra) -> PlanResult:
    """A PlanResult from a verified B-spline solution (any planner that ends in one)."""
    nlp = sol.nlp
    traj = trajectory_of(nlp, sol.x)
    check = sol.check
    return PlanResult(
        status,
        method,
        objective_name,
        sol.objective,
        goal,
        reason=reason,
        release=Release(nlp.theta_t, nlp.theta_dot_t, nlp.radius, nlp.flight_time, traj.duration),
        start_theta=float(traj.evaluate([0.0])[0][0]),
        trajectory=traj,
        margins=dict(zip(GROUPS, map(float, check.margins))),
        margins_normalised=dict(zip(GROUPS, map(float, check.margins_normalised))),
        binding=check.binding(),
        violated=check.violated(),
        samples=check.samples,
        stats=stats,
        **extra,
    )

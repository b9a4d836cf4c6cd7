"""The convex phase-plane planner: a certified optimum, then a trajectory the arm can track.

For each release that reaches the goal:
1. search the start angle θ_0 — a coarse grid, then a bounded 1-D refinement
   (Brent) — solving the phase-plane program (:mod:`.phase_plane`) on a
   coarse grid of cells at every trial angle;
2. solve it once more on the full grid (K cells) at the best θ_0;
3. turn b(θ) into θ(t) (exact for its piecewise-constant acceleration), fit
   the paper's B-spline to it (rest at t = 0 and the release state imposed
   exactly), and polish with the SQP started there;
4. verify the B-spline on the dense grid like every other plan, and compare
   its smallest margin with the release-instant bound (:mod:`.certificate`).

A wall-clock budget (``ConvexOptions.time_limit_s``) is checked before every
solve (each phase-plane program and each polish): once it has run out the
plan is a ``solver_failed`` result whose reason names the limit
(:func:`timed_out`). A single solve is not interrupted.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..model import GROUPS, ThrowModel, bspline, throw_constraints
from ..model.scalar import minimize_bounded
from .certificate import release_bound
from .nlp import NLPOptions, ThrowNLP
from .phase_plane import PhasePlaneOptions, PhasePlaneSolution, solve_phase_plane
from .reasons import unreachable_reason
from .result import Optimality, PlanFailure, PlanResult, PlanStatus, SolverStats, StartRecord, StartSearch, display
from .sqp import SQPOptions, plan_result, release_reproduces_goal, solve_from

MIN_SWEEP = 0.02  # rad: the shortest motion from θ_0 to θ_t the search considers
PRUNE_MARGIN = 1e-6  # a wind-up grid point this far below the best so far is not time-bounded (search_windup)
TIME_LIMIT_REASON = "planning time limit"  # how every timed-out plan's reason begins (its failure: TIME_LIMIT)


class PlanTimeout(Exception):
    """The wall-clock budget ran out between two solves (caught by :func:`plan_convex`)."""


class _Feasible(Exception):
    """A search asked only whether a feasible motion exists found one: it stops there (``until_feasible``)."""

    def __init__(self, search: StartAngleSearch):
        self.search = search


@dataclass(frozen=True)
class Deadline:
    """When planning must stop, on ``time.perf_counter()`` (None: never); checked before each solve."""

    at: float | None = None

    @classmethod
    def after(cls, seconds: float | None) -> Deadline:
        return cls(None if seconds is None else time.perf_counter() + seconds)

    def expired(self) -> bool:
        return self.at is not None and time.perf_counter() >= self.at

    def check(self) -> None:
        if self.expired():
            raise PlanTimeout


NO_DEADLINE = Deadline()


def timed_out_result(goal, limit_s: float, elapsed_s: float = 0.0, method: str = "convex") -> PlanResult:
    """The plan of a goal whose budget of ``limit_s`` ran out (its reason holds the limit, never the time taken)."""
    return PlanResult(PlanStatus.SOLVER_FAILED, method, "maxmin", float("nan"), np.asarray(goal, float),
                      reason=f"{TIME_LIMIT_REASON} of {limit_s:g} s reached before a plan was found",
                      stats=SolverStats("clarabel", solve_time_s=elapsed_s), failure=PlanFailure.TIME_LIMIT)


def timed_out(result: PlanResult) -> bool:
    """Whether ``result`` is a plan that ran out of its time budget."""
    return result.failure is PlanFailure.TIME_LIMIT


@dataclass(frozen=True)
class ConvexOptions:
    phase_plane: PhasePlaneOptions = field(default_factory=PhasePlaneOptions)
    # The search runs on a coarse grid: its objective differs from the full
    # grid's by ~1e-5 near the optimum, far less than it varies with θ_0.
    search_cells: int = 15  # K during the start-angle search
    search_grid: int = 5  # coarse θ_0 samples (tools/bench_plan.py: the objective moves < 1e-7 vs 7)
    # A goal the first search cannot certify is searched again on a finer grid
    # of start angles: its feasible range of θ_0 can be narrow (e.g. near the
    # angle where the part would tip at rest).
    search_grid_fine: int = 15
    search_xtol: float = 5e-3  # rad: Brent's tolerance on θ_0 (the objective is flat there to ~1e-6)
    search_maxiter: int = 6
    polish: SQPOptions = field(default_factory=lambda: SQPOptions(starts=1, refine_rounds=1))
    # Wind-ups (swing back, then throw) are searched only for goals whose
    # monotone optimum is not within ``certified_gap`` of the release bound.
    windup: bool = True
    certified_gap: float = 1e-3
    windup_grid: int = 5  # coarse (θ_turn, θ_0) grid is windup_grid²
    windup_maxfev: int = 20
    # The trajectory the arm tracks: B-splines of these many segments are tried
    # in turn until one comes within polish_tol of the phase-plane optimum.
    spline_segments: tuple[int, ...] = (10, 20)
    polish_tol: float = 1e-3
    # Wall-clock budget of one plan [s] (None: none), checked before every solve.
    time_limit_s: float | None = None

    @property
    def nlp(self) -> NLPOptions:
        return self.polish.nlp


@dataclass(frozen=True)
class StartAngleSearch:
    """The best motion found, and the objective at every start (and turn) angle tried."""

    theta0: float
    theta_turn: float | None  # None: a monotone motion
    solution: PhasePlaneSolution  # on the full grid (``final``) or the search grid
    theta: tuple[float, ...]  # monotone starts tried, sorted
    objective: tuple[float, ...]
    solves: int


def _coarse(options: ConvexOptions) -> PhasePlaneOptions:
    pp = options.phase_plane
    return PhasePlaneOptions(cells=options.search_cells, rounds=pp.rounds, round_tol=pp.round_tol,
                             tie_break=pp.tie_break, max_time_s=pp.max_time_s)


def search_start_angle(model: ThrowModel, release_u, options: ConvexOptions = ConvexOptions(), final: bool = True,
                       cons=None, grid_size: int | None = None, deadline: Deadline = NO_DEADLINE,
                       until_feasible: bool = False) -> StartAngleSearch:
    """The start angle of a monotone motion (θ̇ ≥ 0) that maximises the phase-plane objective.

    A coarse grid of θ_0, then Brent's bounded search around the best. With
    ``final`` the program is solved once more on the full grid at the best
    angle; without, the coarse solution there is returned. With
    ``until_feasible`` (and not ``final``) the search stops at the first
    motion whose smallest margin is positive and returns it: the question
    was only whether one exists; the angles tried until then are the same.
    """
    theta_t = float(release_u[0])
    lo, hi = model.arm.theta_min + 1e-3, theta_t - MIN_SWEEP
    cons = cons if cons is not None else throw_constraints(model, float(release_u[2]))
    coarse = _coarse(options)
    seen: dict[float, PhasePlaneSolution] = {}

    def value(theta0: float) -> float:
        if theta0 not in seen:
            deadline.check()
            seen[theta0] = solve_phase_plane(model, release_u, theta0, coarse, cons)
            if until_feasible and seen[theta0].smallest > 0:
                raise _Feasible(StartAngleSearch(theta0, None, seen[theta0], (theta0,), (seen[theta0].objective,), len(seen)))
        return seen[theta0].objective

    if until_feasible and final:
        raise ValueError("until_feasible asks for the search grid's motions only (final=False)")
    try:
        if hi <= lo:
            theta0 = lo
        else:
            grid = np.linspace(lo, hi, grid_size or options.search_grid)
            values = np.array([value(float(t)) for t in grid])
            i = int(np.argmax(values))
            theta0 = float(grid[i])
            if np.isfinite(values[i]):
                res = minimize_bounded(
                    lambda t: -value(float(t)) if np.isfinite(value(float(t))) else 1e9,
                    (grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]),
                    xatol=options.search_xtol, maxiter=options.search_maxiter,
                )
                if -res.fun >= values[i]:
                    theta0 = float(res.x)
        if final:
            deadline.check()
        solution = solve_phase_plane(model, release_u, theta0, options.phase_plane, cons) if final else None
        if solution is None:
            value(theta0)
            solution = seen[theta0]
        order = sorted(seen)
        return StartAngleSearch(theta0, None, solution, tuple(order), tuple(seen[t].objective for t in order),
                                len(seen) + int(final))
    except _Feasible as found:
        return found.search


def search_windup(model: ThrowModel, release_u, options: ConvexOptions = ConvexOptions(), final: bool = True,
                  cons=None, deadline: Deadline = NO_DEADLINE, until_feasible: bool = False) -> StartAngleSearch:
    """The best wind-up: rest at θ_0, swing back to θ_turn < θ_0, then forward to the release.

    A coarse grid over (θ_turn, θ_0), then Nelder–Mead from the best point. ``until_feasible``: as for
    :func:`search_start_angle`.
    """
    theta_t = float(release_u[0])
    arm = model.arm
    cons = cons if cons is not None else throw_constraints(model, float(release_u[2]))
    coarse = _coarse(options)
    seen: dict[tuple[float, float], PhasePlaneSolution] = {}
    turn_lo, turn_hi = arm.theta_min + 1e-3, theta_t - MIN_SWEEP
    if turn_hi <= turn_lo:
        return None

    def value(x, below: float = -np.inf) -> float:
        turn = float(np.clip(x[0], turn_lo, turn_hi))
        start = float(np.clip(x[1], turn + MIN_SWEEP, arm.theta_max - 1e-3))
        key = (turn, start)
        if key not in seen:
            deadline.check()
            seen[key] = solve_phase_plane(model, release_u, start, coarse, cons, theta_turn=turn, below=below)
            if until_feasible and seen[key].smallest > 0 and not seen[key].unbounded_only:
                raise _Feasible(StartAngleSearch(start, turn, seen[key], (), (), len(seen)))
        return seen[key].objective

    if until_feasible and final:
        raise ValueError("until_feasible asks for the search grid's motions only (final=False)")
    try:
        n = options.windup_grid
        turns = np.linspace(turn_lo, turn_hi, n)
        best, best_x = -np.inf, None
        for turn in turns:
            for frac in np.linspace(0.2, 1.0, n):
                start = turn + MIN_SWEEP + frac * (arm.theta_max - 1e-3 - turn - MIN_SWEEP)
                # a grid point is wanted only if it beats the best so far (a tie keeps the earlier): one too slow
                # for the B-spline that cannot (its time-bounded objective is lower still; PRUNE_MARGIN for the
                # convexification rounds of that program) is not time-bounded. Such a point is never the best, nor,
                # with a negative objective, feasible: its smallest margin is at most objective / (1 + 6 tie-break)
                v = value((turn, start), below=(min(best, 0.0) if until_feasible else best) - PRUNE_MARGIN)
                if v > best:
                    best, best_x = v, (turn, start)
        if not np.isfinite(best):
            return None
        from scipy.optimize import minimize  # (here: a goal certified by its monotone motion needs no scipy.optimize)

        minimize(lambda x: -value(x) if np.isfinite(value(x)) else 1e9, np.array(best_x), method="Nelder-Mead",
                 options={"maxfev": options.windup_maxfev, "xatol": options.search_xtol, "fatol": 1e-7})
        key = max(seen, key=lambda k: seen[k].objective)  # every point Nelder–Mead tried is in ``seen``
        turn, start = key
        if final:
            deadline.check()
        solution = (solve_phase_plane(model, release_u, start, options.phase_plane, cons, theta_turn=turn)
                    if final else seen[key])
        return StartAngleSearch(start, turn, solution, (), (), len(seen) + int(final))
    except _Feasible as found:
        return found.search


def best_motion(model: ThrowModel, release_u, options: ConvexOptions = ConvexOptions(), final: bool = True,
                deadline: Deadline = NO_DEADLINE, mono: StartAngleSearch | None = None, until_feasible: bool = False):
    """The monotone optimum, or a wind-up when the monotone motion is not certified optimal.

    Returns (search, certificate). A wind-up is searched only when the
    monotone optimum's smallest margin is more than ``certified_gap`` below
    the release-instant bound: then a motion that swings back first may do
    better (θ̇ < 0 is outside the monotone program). ``mono``: the monotone
    search with these options and ``final``, when the caller has it already.
    With ``until_feasible`` every search stops at the first feasible motion
    (see :func:`search_start_angle`): the answer is then that motion, and
    otherwise the one the whole search gives.
    """
    cons = throw_constraints(model, float(release_u[2]))
    cert = release_bound(cons, float(release_u[0]), float(release_u[1]))
    if mono is None:
        mono = search_start_angle(model, release_u, options, final, cons, deadline=deadline, until_feasible=until_feasible)
    if cert.upper_bound - mono.solution.smallest <= options.certified_gap or (until_feasible and mono.solution.smallest > 0):
        return mono, cert
    fine = search_start_angle(model, release_u, options, final, cons, grid_size=options.search_grid_fine, deadline=deadline,
                              until_feasible=until_feasible)
    if until_feasible and fine.solution.smallest > 0:
        return replace(fine, solves=fine.solves + mono.solves), cert
    if fine.solution.objective > mono.solution.objective:
        fine = replace(fine, solves=fine.solves + mono.solves)
        mono = fine
    else:
        mono = replace(mono, solves=fine.solves + mono.solves)
    if not options.windup or cert.upper_bound - mono.solution.smallest <= options.certified_gap:
        return mono, cert
    wind = search_windup(model, release_u, options, final, cons, deadline=deadline, until_feasible=until_feasible)
    if wind is not None and (wind.solution.objective > mono.solution.objective + 1e-9
                             or (until_feasible and wind.solution.smallest > 0)):
        wind = StartAngleSearch(wind.theta0, wind.theta_turn, wind.solution, mono.theta, mono.objective,
                                mono.solves + wind.solves)
        return wind, cert
    return StartAngleSearch(mono.theta0, None, mono.solution, mono.theta, mono.objective,
                            mono.solves + (wind.solves if wind else 0)), cert


def phase_plane_trajectory(sol: PhasePlaneSolution, n_segments: int, dt_bounds: tuple[float, float]):
    """B-spline control points and Δt fitted to the phase-plane motion.

    θ̇(0) = 0, θ(t_n) = θ_t and θ̇(t_n) = θ̇_t are imposed exactly (a KKT solve);
    θ and Δt·θ̇ are matched in least squares on 40 samples per segment.
    """
    T = sol.duration
    dt = float(np.clip(T / n_segments, *dt_bounds))
    t = np.linspace(0.0, n_segments * dt, 40 * n_segments + 1)
    theta, theta_dot = sol.motion(np.minimum(t, T))
    P, dP, _ = bspline.matrices_at(t / dt, n_segments)
    A_ls = np.vstack([P, dP])  # dP @ c = Δt θ̇
    y_ls = np.concatenate([theta, dt * theta_dot])
    n = n_segments
    E = np.zeros((3, n + 3))
    E[0, 2], E[0, 0] = 1.0, -1.0
    E[1, n : n + 3] = (1 / 6, 4 / 6, 1 / 6)
    E[2, n + 2], E[2, n] = 0.5, -0.5
    last = sol.segments[-1]
    e = np.array([0.0, last.theta[-1], dt * np.sqrt(last.b[-1])])
    kkt = np.block([[A_ls.T @ A_ls, E.T], [E, np.zeros((3, 3))]])
    return np.linalg.solve(kkt, np.concatenate([A_ls.T @ y_ls, e]))[: n + 3], dt


def plan_convex(model: ThrowModel, goal, options: ConvexOptions = ConvexOptions()) -> PlanResult:
    """Plan a throw to goal z = (x [m], y [m], φ [rad], ẏ [m/s]) with the phase-plane program.

    With ``options.time_limit_s`` the plan stops at the first solve after the budget has run out.
    """
    t_start = time.perf_counter()
    goal = np.asarray(goal, float)
    try:
        return _plan_convex(model, goal, options, Deadline.after(options.time_limit_s), t_start)
    except PlanTimeout:
        return timed_out_result(goal, options.time_limit_s, time.perf_counter() - t_start)


def _plan_convex(model: ThrowModel, goal: np.ndarray, options: ConvexOptions, deadline: Deadline, t_start: float) -> PlanResult:
    usable = model.feasible_releases(goal)
    if not usable:  # every root, with the limits each breaks, says why
        return PlanResult(
            PlanStatus.INFEASIBLE, "convex", "maxmin", float("nan"), goal, reason=unreachable_reason(model.releases(goal), model),
            stats=SolverStats("clarabel", solve_time_s=time.perf_counter() - t_start), failure=PlanFailure.OUT_OF_REACH,
        )
    best = None
    records = []
    solves = 0
    for root in usable:
        search, cert = best_motion(model, root.u, options, deadline=deadline)
        solves += search.solves
        if best is None or search.solution.objective > best[1].solution.objective:
            best = (root, search, cert)
    root, search, cert = best
    cons = throw_constraints(model, float(root.u[2]))
    start_search = StartSearch(search.theta, search.objective)
    pp = search.solution
    if not pp.ok or pp.smallest < 0:
        reason = _why_infeasible(model, root.u, pp, cert, cons)
        return PlanResult(
            PlanStatus.INFEASIBLE if pp.ok else PlanStatus.SOLVER_FAILED, "convex", "maxmin", float("nan"), goal,
            reason=reason, stats=SolverStats("clarabel", starts=solves, solve_time_s=time.perf_counter() - t_start),
            certificate=Optimality(cert.upper_bound, float("nan")), start_search=start_search,
            failure=PlanFailure.NO_FEASIBLE_MOTION if pp.ok else PlanFailure.NOT_SOLVED,
        )
    t0 = time.perf_counter()
    sol, feasible = None, False
    windup = search.theta_turn is not None
    for n_segments in options.spline_segments[-1:] if windup else options.spline_segments:
        # the paper's 10 segments follow a monotone motion; a wind-up needs more
        if feasible and deadline.expired():
            break  # out of time, but with a feasible trajectory in hand
        deadline.check()
        candidate, ok = _track(model, goal, root.u, pp, n_segments, options)
        if sol is None or (ok and (not feasible or candidate.objective > sol.objective)):
            sol, feasible = candidate, ok
        if feasible and sol.objective >= pp.objective - options.polish_tol:
            break
    records.append(StartRecord(sol.objective, sol.converged, feasible, float(sol.check.samples.theta[0]),
                               float(sol.check.samples.t[-1]), sol.iterations, time.perf_counter() - t0))
    smallest = float(np.min(sol.check.margins_normalised))
    stats = SolverStats("clarabel+slsqp", starts=solves, converged=int(sol.converged), feasible=int(feasible),
                        iterations=sol.iterations, solve_time_s=time.perf_counter() - t_start, records=tuple(records))
    status = PlanStatus.OPTIMAL if feasible else PlanStatus.INFEASIBLE
    reason = None if feasible else (
        "the B-spline fitted to the phase-plane optimum violates " + min(sol.check.reports, key=lambda r: r.normalised).describe()
    )
    return plan_result(
        status, model, goal, "maxmin", sol, stats, reason, method="convex",
        certificate=Optimality(cert.upper_bound, max(cert.upper_bound - smallest, 0.0)),
        start_search=start_search, failure=None if feasible else PlanFailure.SPLINE_VIOLATES,
    )


def _track(model, goal, release_u, pp: PhasePlaneSolution, n_segments: int, options: ConvexOptions):
    """A B-spline with ``n_segments`` fitted to the phase-plane motion and polished by SQP; (solution, feasible)."""
    nlp_options = replace(options.nlp, n_segments=n_segments)
    nlp = ThrowNLP(model, release_u, nlp_options)
    ctrl, dt = phase_plane_trajectory(pp, n_segments, (nlp_options.dt_min, nlp_options.dt_max))
    sol = solve_from(model, release_u, nlp.with_margins(ctrl, dt), replace(options.polish, nlp=nlp_options))
    fitted = _fit_solution(model, release_u, nlp, ctrl, dt)
    polished_ok = sol.converged and sol.check.feasible and release_reproduces_goal(model, goal, release_u, sol)
    if not polished_ok or (fitted.check.feasible and fitted.objective > sol.objective):
        sol = fitted  # the fit alone is a valid B-spline motion
    return sol, bool(sol.check.feasible and release_reproduces_goal(model, goal, release_u, sol))


def _fit_solution(model, release_u, nlp: ThrowNLP, ctrl, dt):
    """The fitted B-spline as a solution record (no SQP)."""
    from .sqp import SQPSolution, trajectory_of
    from .verify import verify

    x = nlp.with_margins(ctrl, dt)
    check = verify(model, nlp.radius, trajectory_of(nlp, x))
    return SQPSolution(x, nlp, check, nlp.objective_value(check.margins_normalised), True, 0)


def _why_infeasible(model, release_u, pp: PhasePlaneSolution, cert, cons) -> str:
    """Name the limit that makes the goal impossible and how far off it is."""
    if not pp.ok:
        return f"the phase-plane program could not be solved (Clarabel status {pp.status})"
    if cert.upper_bound < 0:
        names = " and ".join(cert.binding)
        return (
            f"at the release (θ_t = {release_u[0]:.3f} rad, θ̇_t = {release_u[1]:.2f} rad/s) no acceleration satisfies "
            f"{names}: the best is short by {-cert.upper_bound:.3f} of scale"
        )
    g = int(np.argmin(pp.margins))
    value, unit = display(GROUPS[g], -pp.margins[g] * cons.scales[g])
    return (
        f"no motion from rest (with or without a swing back) keeps {GROUPS[g]} within its limit: from the best start angle "
        f"{pp.theta0:.3f} rad it still misses by {value:.3g} {unit} ({-pp.margins[g]:.3f} of scale)"
    )

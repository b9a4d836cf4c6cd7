"""Compile a job into an ordered list of throw goals.

For each throw: where the part must end up (its nest, or its mated pose on a
fixture or an earlier part) gives, with the resting pose it arrives in on the
arm, the goal (x, y, φ) of its CoM (:func:`cell.task.geometry.scene.goal_pose`); the
ẏ windows are the intersection of the planner's (what the arm can do) and the
clear ones (what misses every body), and the job's rule picks ẏ in them
(:mod:`cell.task.compile.ydot`); the planner plans that goal and the flight of its
release is swept once more, certified. Throws happen in arrival order; every
part placed becomes an obstacle for the throws after it.

Sorting: every arriving part is scored against every nest its rules allow
(in the static cell), the parts are assigned to nests optimally
(:func:`cell.task.compile.assign.assign`), then thrown in order with the parts
already placed as obstacles; a throw an earlier part blocks has its pair
struck out and the assignment is solved again. The scores and the assigned
throws are computed on the compile's workers (:mod:`.fork_map`): a nest between
two neighbouring nests after them, its window edges looked for where theirs
lie; each throw in the cell it meets if the throws before it place their parts.
Assembling: the steps in order, each onto its fixture or earlier step.

Results, not exceptions: a goal without a clear, feasible throw is a goal
with ``feasible = False`` and a reason.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from cell.model import ThrowModel
from cell.plan import PlanFailure, PlanResult, plan, reset_caches, ydot_windows
from cell.plan.convex import ConvexOptions
from cell.plan.windows import margin_at

from ..files.axes import R_AP
from ..files.nominal import throw_model
from ..files.specs import PartSpec
from ..geometry.braked_arm import BrakedArm
from ..geometry.clearance import ClearanceReport, Motion, sweep
from ..geometry.planar import project
from ..geometry.scene import Nest, Placed, goal_pose, held_in, placed_on
from ..geometry.shapes import part_pieces
from .assign import assign
from .cache import CacheWarning, CompileCache, job_key, register
from .cache import goal_key as cached_goal_key
from .fork_map import fork_map
from .goal_work import GoalWork
from .job import Arrival, JobSpec
from .ydot import GoalWindows, Prober, Window, goal_windows
from .ydot_rules import YdotRule, pick, ydot_rule


@dataclass(frozen=True)
class CompileOptions:
    """How finely the compiler looks. Lengths in m, velocities in m/s."""

    ydot_step: float = 0.05  # the clearance grid inside each of the arm's windows
    edge_tol: float = 1e-3  # window ends bisected to this
    probe_tol: float = 2e-4  # clearance tolerance while scanning ẏ
    final_tol: float = 5e-5  # clearance tolerance of the chosen flight (certified either way)
    inset: float = 0.01  # a rule's optimum on a window's side is taken this far inside
    retries: int = 4  # steps inward when the planner cannot plan the ẏ picked (doubling each time)
    # processes that score the nests: a fixed number, not the machine's cores, so that a compile gives the same
    # numbers to the last bit on any machine (1: in this process)
    workers: int = 2


class GoalFailure(str, Enum):
    """Why a goal has no clear, feasible throw, as data (its ``reason`` says it in words)."""

    NO_YDOT = "no_ydot"  # no ẏ the rule accepts is both feasible for the arm and clear
    PLAN_FAILED = "plan_failed"  # the planner finds no feasible motion for the ẏ picked (``plan_failure``: why)
    FLIGHT_BLOCKED = "flight_blocked"  # the planned flight hits a body
    UNASSIGNED = "unassigned"  # the assignment leaves the part without a nest


@dataclass(frozen=True)
class ThrowGoal:
    """One throw of a compiled job.

    ``x``, ``y`` [m] and ``phi`` [rad] are the goal of the part's CoM and of
    its u–v frame; ``ydot`` [m/s] the vertical velocity chosen (None when no
    clear, feasible throw exists); ``windows`` the feasible, clear windows of
    ẏ with what bounds each side; ``clearance`` the certified clearance of the
    planned flight; ``plan`` the planner's result for the goal; ``failure``
    why there is no throw (None: there is one), with the planner's own
    ``plan_failure`` when it is the plan that failed.
    """

    order: int
    part: str
    resting_pose: str
    target: str
    rule: str
    x: float
    y: float
    phi: float
    ydot: float | None
    windows: tuple[Window, ...]
    arm_windows: tuple[tuple[float, float], ...]
    clearance: ClearanceReport | None = field(repr=False)
    plan: PlanResult | None = field(repr=False)
    why: str = ""
    reason: str | None = None
    vx: float = float("nan")  # horizontal velocity of the planned flight [m/s]
    failure: GoalFailure | None = None
    plan_failure: PlanFailure | None = None

    @property
    def approach(self) -> float | None:
        """Angle of the velocity at the goal below the horizontal [rad] (π/2: straight down), None without a throw."""
        if self.ydot is None or not np.isfinite(self.vx):
            return None
        return float(np.arctan2(-self.ydot, abs(self.vx)))

    @property
    def feasible(self) -> bool:
        return self.reason is None

    @property
    def window(self) -> Window | None:
        """The window the chosen ẏ lies in."""
        if self.ydot is None:
            return None
        return next((w for w in self.windows if w.lo - 1e-9 <= self.ydot <= w.hi + 1e-9), None)

    @property
    def bounded_by(self) -> tuple[str, ...]:
        """What bounds the chosen window: (below, above); ``arm`` where the arm's own limits do."""
        w = self.window
        return () if w is None else (w.lo_bound, w.hi_bound)


@dataclass(frozen=True)
class CompiledJob:
    job: str
    goals: tuple[ThrowGoal, ...]
    compile_time_s: float
    cached: bool = False  # read back whole from the compile cache

    @property
    def feasible(self) -> bool:
        return all(g.feasible for g in self.goals)


register(CompiledJob, ThrowGoal, GoalFailure, Window)  # what a compile's cache entries are made of


class _Context:
    """What one compile shares: the job, options, models, and each goal's :class:`~.goal_work.GoalWork`."""

    def __init__(self, job: JobSpec, options: CompileOptions, progress=None, cache: CompileCache | None = None):
        self.job, self.options, self.cache = job, options, cache
        self.progress = progress or (lambda *a, **k: None)  # progress("compile", step=, done=, total=, ...)
        self.models: dict[tuple[str, str], ThrowModel] = {}
        self.braked: dict[tuple[str, str], BrakedArm] = {}
        self.work: dict[tuple, GoalWork] = {}  # goal key → what the compile found about it
        self._stored: dict[tuple, tuple] = {}  # goal key → (its cache key, the size of what the cache held)

    @property
    def cap(self) -> float:
        """Clearance beyond the margin that ``clear`` still pays for [m]: one margin more, at least 3 mm."""
        return max(self.job.margin, 3e-3)

    def ydot_rule(self, rule: str | float) -> YdotRule:
        """The rule a sort rule or an assembly step names (a word or an explicit ẏ), with this compile's settings."""
        return ydot_rule(rule, cap=self.cap, inset=self.options.inset)

    def model(self, part: PartSpec, pose: str) -> ThrowModel:
        key = (part.name, pose)
        if key not in self.models:
            self.models[key] = throw_model(self.job.layout, part, pose)
        return self.models[key]

    def braked_arm(self, part: PartSpec, pose: str) -> BrakedArm:
        """The arm after a release of this part, a body every flight keeps the job's margin from."""
        key = (part.name, pose)
        if key not in self.braked:
            self.braked[key] = BrakedArm.of(self.job.layout, self.model(part, pose), self.job.margin)
        return self.braked[key]

    @staticmethod
    def goal_key(part: PartSpec, pose: str, x: float, y: float, phi: float) -> tuple:
        return (part.name, pose, round(x, 12), round(y, 12), round(phi, 12))

    def goal(self, part: PartSpec, pose: str, x: float, y: float, phi: float) -> GoalWork:
        """The work on this goal so far (what the compile cache holds of it, the first time it is asked for)."""
        key = self.goal_key(part, pose, x, y, phi)
        if key not in self.work:
            work = None
            if self.cache is not None:
                cache_key = cached_goal_key(self.model(part, pose), (x, y, phi), flying_pieces(part, pose),
                                     self.braked_arm(part, pose), self.options)
                stored = self.cache.get("goal", cache_key)
                if stored is not None:
                    try:
                        work = GoalWork.from_payload(stored, self.model(part, pose))
                    except (ValueError, TypeError, KeyError, AttributeError) as e:
                        warnings.warn(f"ignoring the compile cache's entry of goal {key}: {e}", CacheWarning, stacklevel=2)
                self._stored[key] = (cache_key, _size(work))
            self.work[key] = work if work is not None else GoalWork()
        return self.work[key]

    def merge(self, found: dict) -> None:
        """Take in the goals' work a worker found (goal key → GoalWork)."""
        for k, work in found.items():
            if self.work.get(k) is not work:  # (from a worker)
                self.goal(self.job.parts[k[0]], k[1], *k[2:]).merge(work)

    def arm_windows(self, part: PartSpec, pose: str, x: float, y: float, phi: float, hints=()):
        """The planner's ẏ windows of the goal, found once (``hints``: where their edges are expected)."""
        work = self.goal(part, pose, x, y, phi)
        if work.windows is None:
            work.windows = ydot_windows(self.model(part, pose), x, y, phi, exact=False, hints=hints)
        return work.windows

    def plan(self, part: PartSpec, pose: str, goal, ydot: float) -> PlanResult:
        """The plan of (x, y, φ, ẏ), made once."""
        plans = self.goal(part, pose, *goal).plans
        if ydot not in plans:
            plans[ydot] = plan(self.model(part, pose), [*goal, ydot])
        return plans[ydot]

    def margin(self, part: PartSpec, pose: str, goal, ydot: float) -> float:
        """The best smallest margin of any throw to (x, y, φ, ẏ) (a score), found once."""
        margins = self.goal(part, pose, *goal).margins
        if ydot not in margins:
            margins[ydot] = margin_at(self.model(part, pose), *goal, ydot, ConvexOptions())
        return margins[ydot]

    def store(self) -> None:
        """Put the work on every goal that grew into the compile cache."""
        for key, work in self.work.items():
            if key in self._stored:
                cache_key, before = self._stored[key]
                if _size(work) != before:
                    self.cache.put("goal", cache_key, work.payload())


def _size(work: GoalWork | None) -> tuple:
    """How much a goal's work holds (what tells whether it grew)."""
    if work is None:
        return ()
    verdicts = sum(len(v) for flights in work.verdicts.values() for v in flights.values())
    known = -1 if work.windows is None else len(work.windows.known)
    return (known, len(work.releases), verdicts, len(work.plans), len(work.margins))


def flying_pieces(part: PartSpec, pose: str) -> tuple[np.ndarray, ...]:
    """The part's convex pieces in its u–v frame about its CoM, (k, 2) m each: what the clearance check sweeps."""
    com = np.asarray(part.mesh.center_mass, float)
    return project([p - com for p in part_pieces(part)], R_AP(part.pose(pose)))


def _windows(ctx: _Context, part, pose, goal, bodies, hints: Hints | None = None) -> tuple[Prober, GoalWindows]:
    """The goal's ẏ windows among ``bodies``; their edges are looked for first where ``hints`` (a neighbour's)
    or this goal's windows in the static cell put them (the same edges either way: :func:`.ydot.goal_windows`)."""
    o = ctx.options
    x, y, phi = goal
    work = ctx.goal(part, pose, x, y, phi)
    prober = Prober(ctx.model(part, pose), flying_pieces(part, pose), bodies, x, y, phi, tol=o.probe_tol,
                    arm=ctx.braked_arm(part, pose), releases=work.releases, verdicts=work.book(o.probe_tol))
    hints = hints or Hints()
    clear = hints.clear if work.clear is None else tuple(v for w in work.clear for v in w)
    gw = goal_windows(prober, ctx.arm_windows(part, pose, x, y, phi, hints.arm), step=o.ydot_step, edge_tol=o.edge_tol,
                      hints=clear)
    if work.clear is None:
        work.clear = tuple((w.lo, w.hi) for w in gw.windows)
    return prober, gw


@dataclass(frozen=True)
class Hints:
    """Where a goal's window edges are expected [m/s]: the planner's (``arm``) and the clear ones (``clear``)."""

    arm: tuple[float, ...] = ()
    clear: tuple[float, ...] = ()

    @classmethod
    def between(cls, left: GoalWork, right: GoalWork, w: float) -> Hints:
        """Edges interpolated between two neighbouring goals' (``w`` of the way from ``left`` to ``right``)."""
        def mix(a, b) -> tuple[float, ...]:
            if a is None or b is None:
                return ()
            if len(a) != len(b):  # a window more on one side: each side's own edges
                return tuple(v for pair in (*a, *b) for v in pair)
            return tuple((1.0 - w) * p + w * q for pa, pb in zip(a, b) for p, q in zip(pa, pb))

        arm = [None if g.windows is None else g.windows.windows for g in (left, right)]
        return cls(mix(*arm), mix(left.clear, right.clear))


def solve_goal(ctx: _Context, order: int, arrival: Arrival, part: PartSpec, placed: Placed, bodies,
               rule: YdotRule) -> ThrowGoal:
    """Windows, the rule's ẏ, the plan and the certified clearance of one throw."""
    pose, o = arrival.pose, ctx.options
    goal = goal_pose(placed, R_AP(part.pose(pose)))
    assert goal is not None  # load_job rejected every pose that would need a turn out of the plane
    x, y, phi = goal
    prober, gw = _windows(ctx, part, pose, goal, bodies)
    base = dict(order=order, part=part.name, resting_pose=pose, target=placed.name, rule=rule.name,
                x=x, y=y, phi=phi, windows=gw.windows, arm_windows=tuple(gw.arm.windows))
    ydot, why = pick(rule, gw, prober)
    if ydot is None:
        return ThrowGoal(**base, ydot=None, clearance=None, plan=None, why="", reason=why, failure=GoalFailure.NO_YDOT)
    window = next(w for w in gw.windows if w.lo - 1e-9 <= ydot <= w.hi + 1e-9)
    tries = [ydot]
    if rule.movable:  # a rule that may move ẏ may move it inward
        toward = 1.0 if ydot < (window.lo + window.hi) / 2 else -1.0
        tries += [float(np.clip(ydot + toward * o.inset * 2**k, window.lo, window.hi)) for k in range(o.retries)]
    model = ctx.model(part, pose)
    reason, failure, plan_failure = None, None, None
    for v in tries:
        result = ctx.plan(part, pose, goal, v)
        if not result.feasible:
            reason = f"the planner finds no feasible motion for ẏ = {v:.3f} m/s: {result.reason}"
            failure, plan_failure = GoalFailure.PLAN_FAILED, result.failure
            continue
        rel = result.release
        u = (rel.theta, rel.theta_dot, rel.radius, rel.flight_time)
        motion = Motion.flight(u, model.d, model.gravity)
        report = sweep(flying_pieces(part, pose), motion, prober.bodies_for(u), tol=o.final_tol)
        if report.clear:
            note = "" if v == ydot else f" (moved to {v:.3f} m/s, where the planner finds a clear throw)"
            return ThrowGoal(**base, ydot=v, clearance=report, plan=result, why=why + note, vx=motion.v0[0])
        worst = report.bounding
        reason = f"the planned flight for ẏ = {v:.3f} m/s hits {worst.name} (by {-worst.slack * 1e3:.2f} mm)"
        failure, plan_failure = GoalFailure.FLIGHT_BLOCKED, None
    return ThrowGoal(**base, ydot=ydot, clearance=None, plan=None, why=why, reason=reason, failure=failure,
                     plan_failure=plan_failure)


def compile_job(job: JobSpec, options: CompileOptions = CompileOptions(), progress=None,
                cache: CompileCache | None = None) -> CompiledJob:
    """The throw goals of a loaded job, in throwing order.

    ``progress(event, **info)``, if given, is called as the compile goes: ``("compile", step="score", done=k,
    total=n)`` after each (part, nest) pair is scored, ``("compile", step="goal", done=k, total=n, goal=ThrowGoal)``
    after each throw is solved (a sorting job that re-assigns solves some throws again: ``done`` may go back).
    ``cache`` (:mod:`.cache`): a job compiled before comes from it whole; otherwise each goal's planner work and
    sweep verdicts found there are used, and what this compile adds is stored.
    """
    t0 = time.perf_counter()
    key = None
    if cache is not None:
        key = job_key(job, options)
        hit = cache.get("job", key)
        if _is_compile_of(hit, job):
            return replace(hit, compile_time_s=time.perf_counter() - t0, cached=True)
    ctx = _Context(job, options, progress, cache)
    goals = _sort(ctx) if job.data.sort is not None else _assemble(ctx)
    compiled = CompiledJob(job.name, tuple(goals), time.perf_counter() - t0)
    if cache is not None:
        ctx.store()
        cache.put("job", key, replace(compiled, compile_time_s=0.0))
        cache.trim()
    return compiled


def _is_compile_of(value, job: JobSpec) -> bool:
    """Whether a cache entry looks like a compile of this job (its digest vouches for the rest)."""
    if not isinstance(value, CompiledJob) or value.job != job.name or len(value.goals) != len(job.feed):
        return False
    if not all(isinstance(g, ThrowGoal) for g in value.goals):
        warnings.warn("ignoring a compile cache entry whose goals are not throw goals", CacheWarning, stacklevel=3)
        return False
    return True


# --------------------------------------------------------------------------- sorting


def _score(ctx: _Context, arrival: Arrival, nest: Nest, rule, cache: dict, hints: Hints | None = None) -> float:
    """The planner's margin for the throw the rule picks into ``nest``, in the static cell (−inf if none)."""
    key = (arrival.part, arrival.pose, nest.name)
    if key not in cache:
        job = ctx.job
        part = job.parts[arrival.part]
        goal = _goal_of(part, arrival, nest)
        prober, gw = _windows(ctx, part, arrival.pose, goal, job.scene.bodies(job.margin, nest), hints)
        ydot, _ = pick(ctx.ydot_rule(rule.rule("clear")), gw, prober)
        cache[key] = -np.inf if ydot is None else ctx.margin(part, arrival.pose, goal, ydot)
    return cache[key]


def _score_all(ctx: _Context) -> dict:
    """Every (arrival kind, nest) score the assignment will look up, on the compile's workers (:mod:`.fork_map`).

    Returns the cache :func:`_score` reads; each goal's work (:class:`~.goal_work.GoalWork`: the planner's
    windows, the releases and the sweeps' verdicts of its probes, its score) comes back too, into
    ``ctx.work``, for the throws that use it.
    """
    job = ctx.job
    todo: dict[tuple, tuple] = {}
    for arrival in job.feed:
        for nest in job.scene.nests:
            rule = job.rule_for(arrival, nest)
            if rule is not None:
                todo.setdefault((arrival.part, arrival.pose, nest.name), (arrival, nest, rule))

    items = list(todo.values())
    goals = [_goal_of(job.parts[a.part], a, n) for a, n, _ in items]
    later = _between_neighbours(items, goals)  # scored second, from their neighbours' edges

    def key_of(i: int) -> tuple:
        arrival = items[i][0]
        return ctx.goal_key(job.parts[arrival.part], arrival.pose, *goals[i])

    def one(i: int):
        arrival, nest, rule = items[i]
        hints = None
        if i in later:
            w = _fraction(goals[i - 1], goals[i], goals[i + 1])
            (left, _, _), (right, _, _) = items[i - 1], items[i + 1]
            hints = Hints.between(ctx.goal(job.parts[left.part], left.pose, *goals[i - 1]),
                                  ctx.goal(job.parts[right.part], right.pose, *goals[i + 1]), w)
        value = _score(ctx, arrival, nest, rule, {}, hints)
        key = key_of(i)
        return value, ({key: ctx.work[key]} if key in ctx.work else {})

    cache: dict = {}
    count = [0]

    def scored_one():
        count[0] += 1
        ctx.progress("compile", step="score", done=count[0], total=len(todo))

    ctx.progress("compile", step="score", done=0, total=len(todo))
    keys = list(todo)
    for batch in ([i for i in range(len(items)) if i not in later], sorted(later)):
        scored = fork_map(one, batch, ctx.options.workers, chunk_start=reset_caches, on_item=scored_one)
        for i, (value, found) in zip(batch, scored):
            cache[keys[i]] = value
            ctx.merge(found)
    return cache


def _goal_of(part: PartSpec, arrival: Arrival, nest: Nest) -> tuple[float, float, float]:
    goal = goal_pose(held_in(part, nest, nest.name), R_AP(part.pose(arrival.pose)))
    assert goal is not None  # load_job rejected every pose that would need a turn out of the plane
    return goal


NEIGHBOUR_M = 0.3  # goals this close, one between two others on a line, take their window edges as hints


def _between_neighbours(items, goals) -> set[int]:
    """The items to score after both their neighbours in the list (a pallet's nests, one pitch apart): an item
    whose goal lies on the segment between theirs, of the same part, pose and φ, and no farther than
    :data:`NEIGHBOUR_M` from either; never two in a row (each one's neighbours are scored first)."""
    later: set[int] = set()
    for i in range(1, len(items) - 1):
        if i - 1 in later:
            continue
        (a0, _, _), (a1, _, _), (a2, _, _) = items[i - 1], items[i], items[i + 1]
        if not ((a0.part, a0.pose) == (a1.part, a1.pose) == (a2.part, a2.pose)):
            continue
        p0, p1, p2 = (np.asarray(goals[k], float) for k in (i - 1, i, i + 1))
        if abs(p0[2] - p1[2]) > 1e-9 or abs(p2[2] - p1[2]) > 1e-9:
            continue
        d01, d12, d02 = (float(np.hypot(*(u - v)[:2])) for u, v in ((p0, p1), (p1, p2), (p0, p2)))
        if max(d01, d12) <= NEIGHBOUR_M and min(d01, d12) > 0.0 and d01 + d12 - d02 <= 1e-6:
            later.add(i)
    return later


def _fraction(g0, g1, g2) -> float:
    """How far along from g0 to g2 the goal g1 lies (0–1)."""
    d01 = float(np.hypot(g1[0] - g0[0], g1[1] - g0[1]))
    return d01 / (d01 + float(np.hypot(g2[0] - g1[0], g2[1] - g1[1])))


def _sort(ctx: _Context) -> list[ThrowGoal]:
    job = ctx.job
    nests = job.scene.nests
    feed = job.feed
    scores = np.full((len(feed), len(nests)), -np.inf)
    cache = _score_all(ctx)
    for a, arrival in enumerate(feed):
        for j, nest in enumerate(nests):
            rule = job.rule_for(arrival, nest)
            if rule is not None:
                scores[a, j] = _score(ctx, arrival, nest, rule, cache)
    struck = np.zeros_like(scores, bool)
    solved: dict[tuple, ThrowGoal] = {}
    while True:
        plan_ = assign(np.where(struck, -np.inf, scores))
        _solve_ahead(ctx, plan_, solved)
        goals, placed, blocked = [], [], None
        for a, arrival in enumerate(feed):
            j = plan_[a]
            if j is None:
                goals.append(_unassigned(ctx, a, arrival, scores[a], nests, placed))
                ctx.progress("compile", step="goal", done=len(goals), total=len(feed), goal=goals[-1])
                continue
            nest = nests[j]
            part = job.parts[arrival.part]
            rule = job.rule_for(arrival, nest)
            here = held_in(part, nest, nest.name)
            # a restart solves the throws before the struck pair again, in the same cell: reuse them
            key = (arrival.part, arrival.pose, nest.name, tuple(p.name for p in placed))
            if key not in solved:
                solved[key] = solve_goal(ctx, a + 1, arrival, part, here, job.scene.bodies(job.margin, nest, placed),
                                         ctx.ydot_rule(rule.rule("clear")))
            goal = replace(solved[key], order=a + 1)
            if not goal.feasible and placed and np.isfinite(np.where(struck, -np.inf, scores)[a]).sum() > 1:
                blocked = (a, j)  # clear in the empty cell, not now: an earlier part may be in the way; try another nest
                break
            goals.append(goal)
            ctx.progress("compile", step="goal", done=len(goals), total=len(feed), goal=goal)
            if goal.feasible:  # a part that cannot be thrown is not placed
                placed.append(Placed(f"{part.name} in {nest.name}", part, here.X_WF, here.R_FP))
        if blocked is None:
            return goals
        struck[blocked] = True


def _solve_ahead(ctx: _Context, plan_: list, solved: dict) -> None:
    """Solve the assignment's throws on the compile's workers, each in the cell it meets if every throw before it
    places its part (what nearly always happens), into ``solved`` under the key the throws in order look up.

    The throws in order (:func:`_sort`) then find each one solved, unless an earlier throw failed or was struck:
    they solve that one in its real cell, as before. Each throw is the same function of its cell either way.
    """
    job, nests = ctx.job, ctx.job.scene.nests
    todo, placed = [], []
    for a, arrival in enumerate(job.feed):
        j = plan_[a]
        if j is None:
            continue
        nest, part = nests[j], job.parts[arrival.part]
        here = held_in(part, nest, nest.name)
        key = (arrival.part, arrival.pose, nest.name, tuple(p.name for p in placed))
        if key not in solved and all(key != t[0] for t in todo):
            todo.append((key, a, arrival, nest, tuple(placed)))
        placed.append(Placed(f"{part.name} in {nest.name}", part, here.X_WF, here.R_FP))
    if len(todo) < 2 or ctx.options.workers < 2:
        return  # nothing to share out: the throws in order solve it here

    def one(item):
        key, a, arrival, nest, before = item
        part = job.parts[arrival.part]
        goal = solve_goal(ctx, a + 1, arrival, part, held_in(part, nest, nest.name),
                          job.scene.bodies(job.margin, nest, list(before)),
                          ctx.ydot_rule(job.rule_for(arrival, nest).rule("clear")))
        k = ctx.goal_key(part, arrival.pose, goal.x, goal.y, goal.phi)
        return goal, ({k: ctx.work[k]} if k in ctx.work else {})

    for (key, *_), (goal, found) in zip(todo, fork_map(one, todo, ctx.options.workers, chunk_start=reset_caches)):
        solved[key] = goal
        ctx.merge(found)


def _unassigned(ctx: _Context, a: int, arrival: Arrival, row: np.ndarray, nests, placed) -> ThrowGoal:
    """A part the assignment leaves without a nest, and why."""
    job = ctx.job
    options = [n.name for n, s in zip(nests, row) if np.isfinite(s)]
    if not options:  # no nest has a throw at all: say why for the first one its rules allow
        nest = next((n for n in nests if job.rule_for(arrival, n) is not None), None)
        if nest is not None:
            part = job.parts[arrival.part]
            rule = ctx.ydot_rule(job.rule_for(arrival, nest).rule("clear"))
            return solve_goal(ctx, a + 1, arrival, part, held_in(part, nest, nest.name),
                              job.scene.bodies(job.margin, nest, placed), rule)
    why = (f"every nest it could go to ({', '.join(options)}) is given to a part the assignment rates higher"
           if options else "no sort rule sends it to a nest")
    return ThrowGoal(order=a + 1, part=arrival.part, resting_pose=arrival.pose, target="", rule="", x=np.nan, y=np.nan,
                     phi=np.nan, ydot=None, windows=(), arm_windows=(), clearance=None, plan=None, reason=why,
                     failure=GoalFailure.UNASSIGNED)


# --------------------------------------------------------------------------- assembling


def _assemble(ctx: _Context) -> list[ThrowGoal]:
    job = ctx.job
    targets: dict[str, Placed] = {f.name: f for f in job.scene.fixtures}
    placed: list[Placed] = []
    goals = []
    for i, step in enumerate(job.data.assemble):
        arrival = job.feed[i]
        part = job.parts[step.part]
        target = targets[step.onto]
        here = placed_on(part, target.X_WF, step.at, step.name)
        bodies = job.scene.bodies(job.margin, target, placed)
        goals.append(solve_goal(ctx, i + 1, arrival, part, here, bodies, ctx.ydot_rule(step.rule("vertical"))))
        ctx.progress("compile", step="goal", done=len(goals), total=len(job.data.assemble), goal=goals[-1])
        targets[step.name] = here
        if goals[-1].feasible:
            placed.append(here)
    return goals

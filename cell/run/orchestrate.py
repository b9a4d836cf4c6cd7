"""`cell.run`: a whole job on the simulated cell — compile, learn each throw, throw it for real, judge the landing.

For each compiled goal, in throwing order:

1. **learn** the throw on the plant (:func:`cell.learn.learn`, the virtual
   goal of eqs 26–27) with trial throws in the cell as it is at that goal's
   turn — pallets, fixtures, obstacles and the parts placed so far, fixed —
   the part put back on the arm after each trial;
2. **throw** it into the real cell: the last plan that was on target (else
   the trial that came closest), with the parts placed so far free to be
   pushed, the flight watched for contacts, the landing simulated by the
   layout's ``capture`` model;
3. **judge** it (:mod:`cell.run.verdict`) and, if placed, leave it where it
   rests as an obstacle for the throws after it; a part a later throw moves
   out of tolerance no longer counts as placed.

Everything goes to the run's log (:mod:`cell.run.emit`) as it happens. What
went wrong on the way — the planner raising or out of time, a virtual goal out
of reach, frames lost, camera outliers, the grasp lost on the arm, learning
that diverged — never stops the run: each is a warning on /events, part of its
trial on /learning, and a fault of the part's outcome (``PartOutcome.faults``).
Planner faults can be injected (``RunOptions.planner_faults``) to test that.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from cell.json_numbers import finite_or_none
from cell.learn import LearnOptions, error_dict, learn, state_dict
from cell.learn.faults import PlannerFault, with_faults
from cell.learn.issues import GRASP_LOST, PLANNER_ERROR, PLANNER_TIMEOUT
from cell.plan import PlanFailure
from cell.plan.planner import plan as plan_goal
from cell.sim.cell_world import CellContents, cell_plant
from cell.sim.landing import run_production
from cell.sim.settings import part_body, plant_spec
from cell.task.compile.compiler import CompiledJob, ThrowGoal
from cell.task.files.nominal import throw_model
from cell.task.files.units import MM, MS

from . import scene3d
from .result import PartFailure, PartOutcome
from .sim_thrower import SimThrower, command_from_plan
from .verdict import LandingTolerance, judge

IDEAL_SETTLE_S = 0.1  # an ideal capture holds the part at first touch: a short look after the flight is enough


@dataclass(frozen=True)
class RunOptions:
    """How to run a job. ``images`` None: on for jobs of at most ``IMAGE_GOALS`` throws.

    ``plan_time_limit_s``: the wall-clock budget of each plan while learning (None: none); far above
    the ~0.1–1 s a plan takes, so that only a planner that hangs between its solves meets it.
    ``planner_faults``: planner failures to inject while learning (tests; see :mod:`cell.learn.faults`).
    """

    seed: int = 0
    images: bool | None = None
    max_trials: int = 10
    plan_time_limit_s: float | None = 30.0
    planner_faults: tuple[PlannerFault, ...] = ()


IMAGE_GOALS = 12
MISS_FACTOR = 3.0  # a learning that did not converge throws its best trial only within this × the landing tolerance


@dataclass(eq=False)
class PlacedPart:
    """A part in the cell after its throw: where it should be, where it is."""

    order: int
    name: str  # the body's name in the plant and in messages (as the compiler names it)
    part: object  # PartSpec
    R_AP: np.ndarray  # the resting pose it was thrown in
    goal: scene3d.WorldPose  # its compiled goal pose
    expected: scene3d.WorldPose  # where it counts as placed
    pose: scene3d.WorldPose  # where it is


@dataclass(frozen=True, eq=False)
class _Throw:
    """What one goal's learning and production throw share: the goal, its part and model, the plant, the target."""

    goal: ThrowGoal
    part: object  # PartSpec
    body: object  # the plant's PartBody
    model: object  # the nominal ThrowModel
    plant: object  # the cell's Plant, as it is at this goal's turn
    base: dict  # the outcome's order, part, target and capture
    targets: frozenset  # the plant bodies it lands on
    target_nominal: scene3d.WorldPose | None  # a mate's target, where it was meant to be

    @property
    def z_goal(self) -> np.ndarray:
        g = self.goal
        return np.array([g.x, g.y, g.phi, g.ydot])


class JobRun:
    """One run of a compiled job on the plant, writing to a :class:`~cell.run.emit.RunLogger`."""

    def __init__(self, job, compiled: CompiledJob, logger, options: RunOptions, progress=None, spec=None):
        """``spec``: the plant to run on (None: the layout's own; a sweep passes a perturbed one)."""
        self.job, self.compiled, self.logger, self.options = job, compiled, logger, options
        self.progress = progress or (lambda *a, **k: None)
        layout = job.layout.data
        self.capture = layout.capture
        land = layout.landing
        self.tol = LandingTolerance(land.position_tolerance_mm * MM, math.radians(land.angle_tolerance_deg),
                                    math.radians(land.tilt_tolerance_deg), land.rest_speed_mm_s * MM)
        self.settle = land.settle_ms * MS if self.capture == "physics" else IDEAL_SETTLE_S
        self.spec = spec if spec is not None else plant_spec(job.layout)
        self.statics = scene3d.static_bodies(job.scene)
        self.fixtures = [(f.name, f.part, scene3d.placed_pose(f)) for f in job.scene.fixtures]
        self.contact = dict(friction=land.friction, restitution=land.restitution, damping=land.damping_Ns_per_m,
                            stiffness=None if land.stiffness_N_per_mm is None else land.stiffness_N_per_mm * 1e3)
        self.placed: list[PlacedPart] = []
        self.outcomes: dict[int, PartOutcome] = {}
        self.wall_plan = 0.0
        self.wall_sim = 0.0

    # ------------------------------------------------------------------ the cell at a goal's turn
    def contents(self, dynamic: bool) -> CellContents:
        bodies = [scene3d.placed_body(name, part, where) for name, part, where in self.fixtures]
        bodies += [scene3d.placed_body(p.name, p.part, p.pose, dynamic) for p in self.placed]
        return CellContents(self.statics, tuple(bodies), **self.contact)

    def target_of(self, goal: ThrowGoal) -> tuple[str, frozenset, scene3d.WorldPose | None]:
        """(what the JSON calls the target, the plant bodies it lands on, the target's nominal pose for a mate)."""
        if self.job.data.sort is not None:
            return goal.target, frozenset({goal.target.split("[")[0]}), None
        step = self.job.data.assemble[goal.order - 1]
        earlier = next((p for p in self.placed if p.name == step.onto), None)
        if earlier is not None:
            return step.onto, frozenset({step.onto}), earlier.goal
        fixture = next((where for name, _, where in self.fixtures if name == step.onto), None)
        return step.onto, frozenset({step.onto}), fixture  # None: the step it mates with was not placed

    def placed_name(self, goal: ThrowGoal) -> str:
        return f"{goal.part} in {goal.target}" if self.job.data.sort is not None else goal.target

    # ------------------------------------------------------------------ the run
    def run(self) -> list[PartOutcome]:
        goals = self.compiled.goals
        for goal in goals:
            self.progress("goal", goal=goal, total=len(goals))
            self.outcomes[goal.order] = self.throw_goal(goal)
            self.logger.goal_done(self.outcomes[goal.order])
            self.progress("done", goal=goal, outcome=self.outcomes[goal.order])
        return [self.outcomes[g.order] for g in goals]

    def _planner(self, goal: ThrowGoal):
        compiled = goal.plan
        target = np.array([goal.x, goal.y, goal.phi, goal.ydot])

        def planner(model, z):
            w = time.perf_counter()
            try:
                if compiled is not None and np.array_equal(np.asarray(z, float), target):
                    return compiled  # the compiler planned this very goal
                return plan_goal(model, z, seed=self.options.seed, time_limit_s=self.options.plan_time_limit_s)
            finally:
                self.wall_plan += time.perf_counter() - w

        return with_faults(planner, self.options.planner_faults, goal.order)

    def throw_goal(self, goal: ThrowGoal) -> PartOutcome:
        """Learn the goal in the cell as it is now, throw it for real, judge where it lands."""
        target_name, targets, target_nominal = self.target_of(goal) if goal.target else ("", frozenset(), None)
        base = dict(order=goal.order, part=goal.part, target=target_name, capture=self.capture)
        self.logger.event("info", "throw", f"#{goal.order} {goal.part} → {target_name or 'no target'}: start")
        if not goal.feasible:
            faults = _compile_faults(goal)
            return self._refused(base, PartFailure.NO_THROW, f"no throw: {goal.reason}", f"no throw ({goal.reason})",
                                 details={"faults": faults}, faults=tuple(faults))
        if self.job.data.sort is None and target_nominal is None:
            why = f"its target {target_name} was not placed"
            return self._refused(base, PartFailure.TARGET_NOT_PLACED, why, why)
        part = self.job.parts[goal.part]
        model = throw_model(self.job.layout, part, goal.resting_pose)
        body = part_body(part, goal.resting_pose)
        plant = cell_plant(self.spec, body, self.contents(dynamic=False))
        throw = _Throw(goal, part, body, model, plant, base, targets, target_nominal)
        try:
            thrower = SimThrower(plant, model, seed=self.options.seed * 100003 + goal.order)
            run = learn(model, throw.z_goal, thrower, self._planner(goal), LearnOptions(max_trials=self.options.max_trials))
            self._log_trials(throw, thrower, run)
            return self._after_learning(throw, run)
        finally:
            plant.close()

    def _refused(self, base: dict, failure: PartFailure, reason: str, said: str, trials: int = 0, **extra) -> PartOutcome:
        """The outcome of a part that is not thrown into the cell (``said``: what /events says of it)."""
        self.logger.event("error", "verdict", f"#{base['order']} {base['part']}: {said}")
        return PartOutcome(**base, success=False, trials=trials, reason=reason, failure=failure, **extra)

    def _after_learning(self, throw: _Throw, run) -> PartOutcome:
        """Throw the trial learning chose into the cell, unless there is none, or it is too far off to throw."""
        goal, faults = throw.goal, _learning_faults(run)
        best = _production_trial(run)
        not_learned = dict(trials=len(run.trials), faults=tuple(faults),
                           details={"learning": run.reason, "learned": False, "faults": faults, "camera": _camera_totals(run)})
        if best is None:
            return self._refused(throw.base, PartFailure.LEARNING_FAILED, f"learning failed: {run.reason}",
                                 f"nothing to throw ({run.reason})", **not_learned)
        if not run.converged:
            wild = self._wild(best)
            if wild is not None:  # it would miss its nest: do not throw it into the parts already placed
                why = f"not thrown: learning did not converge ({run.reason}); {wild}"
                return self._refused(throw.base, PartFailure.NOT_THROWN, why, why, **not_learned)
            self.logger.event("warning", "learning", f"#{goal.order} {goal.part}: {run.reason}; throwing trial "
                                                     f"{best.index}'s plan"
                                                     + ("" if best.clean else " (its grasp was lost: no trial kept it)"))
        return self._production(throw, best, run, faults)

    def _wild(self, best) -> str | None:
        """Why the best trial of a learning that did not converge is too far off to throw (None: throw it).

        Beyond ``MISS_FACTOR`` times the landing tolerance at the goal, the production throw would miss its
        nest (and could knock parts already placed out of theirs): the part is not thrown.
        """
        e = best.error_measured
        if e.position_m <= MISS_FACTOR * self.tol.position and e.phi_rad <= MISS_FACTOR * self.tol.angle:
            return None
        return (f"its best trial ({best.index}) ended {e.position_m * 1e3:.1f} mm and {np.degrees(e.phi_rad):.1f}° from the goal, "
                f"more than {MISS_FACTOR:g}× the landing tolerance ({self.tol.position * 1e3:.1f} mm, "
                f"{np.degrees(self.tol.angle):.1f}°)")

    def _log_trials(self, throw: _Throw, thrower: SimThrower, run) -> None:
        """Every trial in order: its throw (or its failed plan), its /learning record, a warning per issue."""
        goal = throw.goal
        placed = [(p.part, p.pose) for p in self.placed]
        thrown = iter(thrower.thrown)  # one per trial that threw, with what the camera made of it
        for trial in run.trials:
            label = f"trial {trial.index}"
            if trial.observation is None:  # the plan failed: nothing was thrown
                self.logger.failed_plan(order=goal.order, label=label, part=throw.part, model=throw.model, plan=trial.plan,
                                        virtual_goal=trial.virtual_goal)
            else:
                t = next(thrown)
                self.wall_sim += t.record.wall_time_s
                self.logger.throw(order=goal.order, label=label, part=throw.part, body=throw.body, model=throw.model,
                                  plan=trial.plan, command=t.command, record=t.record, frames_seen=t.frames, fit=t.fit,
                                  true_z=trial.observation.true, virtual_goal=trial.virtual_goal, placed=placed)
            self.logger.json("/learning", "cell.LearningTrial", _trial_dict(goal, trial, run))
            for issue in trial.issues:
                self.logger.event("warning", "learning", f"#{goal.order} {goal.part} {label}: {issue}")
            self.progress("trial", goal=goal, trial=trial)

    def _production(self, throw: _Throw, best, run, faults: list[dict]) -> PartOutcome:
        """The production throw of ``best``'s plan into the cell (parts placed before free to move), and its verdict."""
        goal, log, plan = throw.goal, self.logger, best.plan
        command = command_from_plan(plan, throw.model, plan.release.flight_time + self.settle)
        throw.plant.world.contents = self.contents(dynamic=self.capture == "physics")
        prod = run_production(throw.plant.world, command, throw.targets, self.capture)
        self.wall_sim += prod.trial.wall_time_s
        goal_pose = scene3d.goal_pose_world(goal.x, goal.y, goal.phi, throw.part.pose(goal.resting_pose))
        expected = self._expected(throw, prod, goal_pose)
        landing = judge(prod, f"#{goal.order} {goal.part}", throw.targets, expected, throw.body.R_AP, self.tol)
        rng = np.random.default_rng([self.options.seed, goal.order, 0])
        frames_seen, fit = throw.plant.measure(prod.trial, plan.release.flight_time, rng)
        log.throw(order=goal.order, label="production", part=throw.part, body=throw.body, model=throw.model, plan=plan,
                  command=command, record=prod.trial, frames_seen=frames_seen, fit=fit,
                  true_z=prod.trial.goal_state(plan.release.flight_time), virtual_goal=best.virtual_goal,
                  placed=[(p.part, p.pose) for p in self.placed], contacts=landing.contacts)
        if landing.collision:
            log.event("error", "collision", landing.collision)
        grasp = prod.trial.grasp
        if grasp.state != "held":
            faults = faults + [{"kind": GRASP_LOST, "trial": None, "detail": f"production throw: {grasp.state}: {grasp.detail}"}]
            log.event("warning", "throw", f"#{goal.order} {goal.part} production: {GRASP_LOST}: {grasp.state}: {grasp.detail}")
        self._moved_by(goal, prod)
        if landing.ok:
            self.placed.append(PlacedPart(goal.order, self.placed_name(goal), throw.part, throw.body.R_AP, goal_pose,
                                          expected, landing.pose))
            log.placed_frame(goal.order, landing.pose)
        log.event("info" if landing.ok else "error", "verdict",
                  f"#{goal.order} {goal.part} → {throw.base['target']}: {'placed' if landing.ok else landing.reason} "
                  f"({landing.position_error * 1e3:.2f} mm, {math.degrees(landing.angle_error):.2f}°)")
        details = {"learning": run.reason, "learned": run.converged, "thrown_trial": best.index,
                   "thrown_trial_clean": best.clean, "production_grasp": grasp.state,
                   "rest_speed_mps": landing.rest_speed, "tilt_deg": math.degrees(landing.tilt),
                   "landed_after_release_s": finite_or_none(landing.landed_at), "contacts": list(landing.contacts),
                   "captured_at_s": finite_or_none(prod.captured_at), "faults": faults, "camera": _camera_totals(run)}
        return PartOutcome(**throw.base, success=landing.ok, trials=len(run.trials), position_error=landing.position_error,
                           angle_error=landing.angle_error, collision=landing.collision, reason=landing.reason,
                           failure=landing.failure, learned=run.converged, details=details, faults=tuple(faults))

    def _expected(self, throw: _Throw, prod, goal_pose: scene3d.WorldPose) -> scene3d.WorldPose:
        """Where the part counts as placed: its goal, or for a mate its place on the target as the target lies now."""
        name = next(iter(throw.targets), None)
        if throw.target_nominal is None or name not in prod.placed_after:
            return goal_pose
        p, R = prod.placed_after[name]
        target_actual = scene3d.WorldPose(p, R)
        return target_actual.compose(throw.target_nominal.inverse().compose(goal_pose))

    def _moved_by(self, goal, prod) -> None:
        """Parts placed before that this throw moved: their new pose, and their verdict if out of tolerance."""
        for p in self.placed:
            if p.name not in prod.placed_after:
                continue
            pos, R = prod.placed_after[p.name]
            p.pose = scene3d.WorldPose(pos, R)
            distance, angle, tilt = p.expected.error_to(p.pose, p.R_AP)
            miss = self.tol.miss(distance, angle, tilt)
            if miss:
                why = f"moved by the throw of #{goal.order}: now {miss}"
                old = self.outcomes[p.order]
                if old.success:
                    self.outcomes[p.order] = dataclasses.replace(old, success=False, reason=why, failure=PartFailure.MOVED,
                                                                 position_error=distance, angle_error=angle)
                    self.logger.event("error", "verdict", f"#{p.order} {p.part.name}: {why}")
            self.logger.placed_frame(p.order, p.pose)


def _production_trial(run):
    """The trial whose plan the production throw repeats, or None when nothing was measured.

    The last clean trial on target; else the closest clean one (after divergence: the best); only when
    every measured trial lost its grasp, the closest of those (the outcome's faults say so).
    """
    measured = [t for t in run.trials if t.error_measured is not None]
    if not measured:
        return None
    clean = [t for t in measured if t.clean]
    on_target = [t for t in clean if t.error_measured.within(run.options.tolerance)]
    if on_target:
        return on_target[-1]
    return min(clean or measured, key=lambda t: t.error_measured.ratio(run.options.tolerance))


def _learning_faults(run) -> list[dict]:
    """The issues of every trial as the outcome's faults: {"kind", "trial", "detail"}."""
    return [{"kind": issue.kind, "trial": index, "detail": issue.detail} for index, issue in run.issues]


def _compile_faults(goal: ThrowGoal) -> list[dict]:
    """A planner failure behind a goal the compiler found infeasible (an out-of-reach goal is no fault)."""
    kind = {PlanFailure.RAISED: PLANNER_ERROR, PlanFailure.TIME_LIMIT: PLANNER_TIMEOUT}.get(goal.plan_failure)
    return [] if kind is None else [{"kind": kind, "trial": None, "detail": f"while compiling: {goal.reason}"}]


def _camera_totals(run) -> dict:
    """Frames seen, lost and disturbed, markers seen and outliers rejected, over the learning trials."""
    totals = {"frames": 0, "dropped": 0, "markers": 0, "outliers": 0, "disturbed_frames": 0}
    for t in run.trials:
        camera = t.observation.details.get("camera") if t.observation is not None else None
        for key in totals:
            totals[key] += int((camera or {}).get(key) or 0)
    return totals


def _trial_dict(goal, trial, run) -> dict:
    obs = trial.observation
    e = trial.error_measured
    return {"part": goal.part, "order": goal.order, "throw": f"trial {trial.index}", "trial": trial.index,
            "goal": state_dict(run.goal), "virtual_goal": state_dict(trial.virtual_goal), "measured": state_dict(obs.measured if obs else None),
            "true": state_dict(obs.true if obs else None), "has_measurement": e is not None,
            "error_measured": error_dict(e), "error_true": error_dict(trial.error_true),
            "grasp": obs.grasp if obs else None, "plan_status": trial.plan.status.value, "plan_reason": trial.plan.reason,
            "note": trial.note, "on_target": bool(trial.clean and e.within(run.options.tolerance)),
            "camera": _trial_camera(obs), "issues": [i.to_dict() for i in trial.issues]}


def _trial_camera(obs) -> dict | None:
    """The camera's counts of a trial (frames, dropped, markers, outliers, noise), simulated quantities only."""
    camera = obs.details.get("camera") if obs is not None else None
    keys = ("frames", "dropped", "markers", "outliers", "disturbed_frames", "noise_m")
    return None if camera is None else {k: camera.get(k) for k in keys}

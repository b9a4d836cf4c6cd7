"""`cell.run`: a whole job on the simulated production cell — teach, then produce, on one clock.

**Teach.** For each compiled goal, in throwing order, the cell learns the
throw with trial cycles (:mod:`cell.learn.teach`): the first virtual goal
is predicted from the corrections learned at the goals taught before it, and
when that prediction is sure to land the part no trial is thrown at all;
else the paper's virtual-goal learning (eqs 26–27) runs from it. Trials fly
into the cell as it stands before production — pallets, fixtures and
obstacles (the nests empty) — and each trial's part is taken away after it.

**Produce.** Parts reach the belt's end at the conveyor's rate (or the
feed's times); each waits there until the arm is back at the load pose with
the part before it at rest, is loaded onto the plate in the plant (a part
that settles out of pose is *misloaded* and not thrown), carried to its
throw's start, thrown — the trial learning chose (the last on target, else
the closest), or the predicted plan — into the real cell, where the parts
placed before are free to be knocked, and judged (:mod:`cell.run.verdict`);
while it flies and lands the arm returns. A queue at the belt's end longer
than the conveyor's buffer stops production: the conveyor outruns the arm
(the message gives the rate the cell sustains).

Every cycle is a :mod:`cell.run.cycle` on the plant; a layout without a
conveyor puts each part on the arm at its throw's start instead (no loading,
carry or return, no throughput). Everything goes to the run's log
(:mod:`cell.run.emit`) as it happens. What went wrong on the way — the
planner raising or out of time, a virtual goal out of reach, frames lost,
camera outliers, the grasp lost, a misloaded part, learning that diverged —
never stops the run: each is a warning on /events, part of its trial on
/learning, and a fault of the part's outcome (``PartOutcome.faults``).
Planner faults can be injected (``RunOptions.planner_faults``) to test that.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from cell.json_numbers import finite_or_none
from cell.learn import GoalError, LearnOptions, TargetTolerance, error_dict, state_dict
from cell.learn.faults import PlannerFault, with_faults
from cell.learn.issues import GRASP_LOST, PLANNER_ERROR, PLANNER_TIMEOUT
from cell.learn.teach import Teacher, TeachOptions
from cell.log import foxglove as fx
from cell.plan import PlanFailure
from cell.plan.planner import plan as plan_goal
from cell.sim.cell_world import CellContents, cell_plant
from cell.sim.landing import run_production
from cell.sim.settings import part_body, plant_spec
from cell.sim.throw import RestStop
from cell.task.compile.compiler import CompiledJob, ThrowGoal
from cell.task.files.nominal import throw_model
from cell.task.files.units import MM, MS

from . import scene3d
from .certify import FlightCertifier
from .conveyor import ConveyorSpec, Queue, arrival_times, feed_sets_arrivals, waiting_pose
from .cycle import CycleRunner, CycleTimes, MotionFailed
from .emit import BeltView
from .result import PartFailure, PartOutcome
from .sim_thrower import Misloaded, SimThrower, command_from_plan
from .throughput import PartCycle, Throughput, overflow_message
from .verdict import REST_WINDOW_S, LandingTolerance, judge

IDEAL_SETTLE_S = 0.1  # an ideal capture holds the part at first touch: a short look after the flight is enough
PLACEMENT_SHARE = 0.5  # a prediction lands the part when within this share of the landing tolerance (2σ)
PLACEMENT_YDOT_MPS = 0.05  # ... and of ẏ (which the landing tolerance does not judge)


@dataclass(frozen=True)
class RunOptions:
    """How to run a job. ``images`` None: on for jobs of at most ``IMAGE_GOALS`` throws.

    ``plan_time_limit_s``: the wall-clock budget of each plan while learning (None: none); far above
    the ~0.1–1 s a plan takes, so that only a planner that hangs between its solves meets it.
    ``planner_faults``: planner failures to inject while learning (tests; see :mod:`cell.learn.faults`).
    ``carry_over``: predict each goal's first virtual goal from the goals taught before it, and throw no trial
    when the prediction lands the part (False: the paper's learning at every goal, from the goal itself).
    ``teach_to``: when a trial is on target — ``placing``: within half the landing tolerance (what a throw must
    hit to be placed; ẏ within 0.05 m/s); ``paper``: the paper's 2.5 mm, 0.1°, 0.01 m/s.
    """

    seed: int = 0
    images: bool | None = None
    max_trials: int = 10
    plan_time_limit_s: float | None = 30.0
    planner_faults: tuple[PlannerFault, ...] = ()
    carry_over: bool = True
    teach_to: str = "placing"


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
    base: dict  # the outcome's order, part, target and capture

    @property
    def z_goal(self) -> np.ndarray:
        g = self.goal
        return np.array([g.x, g.y, g.phi, g.ydot])


@dataclass(eq=False)
class _Taught:
    """What the teach phase left for a goal's production: how it was taught, and its learning's outcome so far."""

    throw: _Throw
    teaching: object  # cell.learn.teach.Teaching
    refused: PartOutcome | None = None  # no production throw (no plan, learning failed or too far off)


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
        self.conveyor = ConveyorSpec.of(job.layout)
        placement = TargetTolerance(PLACEMENT_SHARE * self.tol.position, PLACEMENT_SHARE * self.tol.angle, PLACEMENT_YDOT_MPS)
        on_target = placement if options.teach_to == "placing" else TargetTolerance()
        teach = TeachOptions(learn=LearnOptions(max_trials=options.max_trials, tolerance=on_target), placement=placement,
                             predict=options.carry_over)
        self.teacher = Teacher(teach)
        self.placed: list[PlacedPart] = []
        self.outcomes: dict[int, PartOutcome] = {}
        self.taught: dict[int, _Taught] = {}
        self.queue = Queue()
        self.cycles: list[PartCycle] = []
        self.throughput: Throughput | None = None
        self.teach_end = 0.0
        self.arm_theta = None  # where the plant's arm is between cycles (None: at the load pose)
        self.wall_plan = 0.0
        self.wall_sim = 0.0

    # ------------------------------------------------------------------ the cell at a goal's turn
    def contents(self, dynamic: bool, placed: bool = True) -> CellContents:
        bodies = [scene3d.placed_body(name, part, where) for name, part, where in self.fixtures]
        if placed:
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

    def _target_name(self, goal: ThrowGoal) -> str:
        """What the JSON calls the target: the nest, or the fixture or step an assembly step mates onto."""
        if not goal.target:
            return ""
        return goal.target if self.job.data.sort is not None else self.job.data.assemble[goal.order - 1].onto

    def placed_name(self, goal: ThrowGoal) -> str:
        return f"{goal.part} in {goal.target}" if self.job.data.sort is not None else goal.target

    @property
    def clock(self) -> float:
        """The run's clock [s]: the logger's (one that writes nothing, a sweep's, still keeps it)."""
        return self.logger.clock * 1e-9

    # ------------------------------------------------------------------ the run
    def run(self) -> list[PartOutcome]:
        goals = self.compiled.goals
        self.logger.event("info", "teach", f"teach phase: {len(goals)} goals")
        for goal in goals:
            self.progress("goal", goal=goal, total=len(goals))
            self.teach_goal(goal)
        self.teach_end = self.clock
        self.produce_all(goals)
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

    def _plant_for(self, throw: _Throw, dynamic: bool, placed: bool):
        plant = cell_plant(self.spec, throw.body, self.contents(dynamic=dynamic, placed=placed))
        runner = None if self.conveyor is None else CycleRunner(plant, throw.model, throw.body, self.conveyor,
                                                                 seed=self.options.seed * 100003 + throw.goal.order,
                                                                 theta=self.arm_theta)
        return plant, runner

    # ------------------------------------------------------------------ teach
    def teach_goal(self, goal: ThrowGoal) -> None:
        """Teach one goal (trial cycles into the cell before production), or decide it needs no trial."""
        base = dict(order=goal.order, part=goal.part, target=self._target_name(goal), capture=self.capture)
        part = self.job.parts[goal.part]
        throw = _Throw(goal, part, part_body(part, goal.resting_pose), throw_model(self.job.layout, part, goal.resting_pose),
                       base)
        if not goal.feasible:
            faults = _compile_faults(goal)
            self.taught[goal.order] = _Taught(throw, None, self._refused(
                base, PartFailure.NO_THROW, f"no throw: {goal.reason}", f"no throw ({goal.reason})",
                details={"faults": faults}, faults=tuple(faults)))
            return
        plant, runner = self._plant_for(throw, dynamic=False, placed=False)
        try:
            thrower = SimThrower(plant, throw.model, seed=self.options.seed * 100003 + goal.order, cycles=runner)
            try:
                certify = FlightCertifier.for_goal(self.job, goal, throw.model)
                teaching = self.teacher.teach(throw.model, throw.z_goal, thrower, self._planner(goal), certify)
            except MotionFailed as err:
                self.taught[goal.order] = _Taught(throw, None, self._refused(
                    base, PartFailure.NO_THROW, f"no cycle: {err}", f"no cycle ({err})"))
                return
            self._log_teaching(throw, thrower, teaching)
            self.taught[goal.order] = _Taught(throw, teaching, self._after_learning(throw, teaching))
        finally:
            if runner is not None:
                self.arm_theta = runner.theta
            plant.close()

    def _log_teaching(self, throw: _Throw, thrower: SimThrower, teaching) -> None:
        goal, p = throw.goal, teaching.prediction
        said = "no trial needed" if teaching.skipped else f"{teaching.trials} trial(s) from the {teaching.started}"
        if teaching.note:
            said += f" (not from the uncertain prediction: {teaching.note})"
        if p.points:
            said += (f"; predicted from {p.points} throws: correction ({p.mean[0] * 1e3:+.1f}, {p.mean[1] * 1e3:+.1f}) mm, "
                     f"{math.degrees(p.mean[2]):+.2f}°, {p.mean[3]:+.3f} m/s ± ({p.std[0] * 1e3:.1f}, {p.std[1] * 1e3:.1f}) mm, "
                     f"{math.degrees(p.std[2]):.2f}°, {p.std[3]:.3f} m/s")
        self.logger.event("info", "teach", f"#{goal.order} {goal.part} → {throw.base['target']}: {said}")
        if teaching.run is not None:
            self._log_trials(throw, thrower, teaching.run)

    def _refused(self, base: dict, failure: PartFailure, reason: str, said: str, trials: int = 0, **extra) -> PartOutcome:
        """The outcome of a part that is not thrown into the cell (``said``: what /events says of it)."""
        self.logger.event("error", "verdict", f"#{base['order']} {base['part']}: {said}")
        return PartOutcome(**base, success=False, trials=trials, reason=reason, failure=failure, **extra)

    def _after_learning(self, throw: _Throw, teaching) -> PartOutcome | None:
        """None when the goal has a throw for production; else the outcome of a part that will not be thrown."""
        run = teaching.run
        if run is None:
            return None
        faults = _learning_faults(run)
        best = _production_trial(run)
        not_learned = dict(trials=len(run.trials), faults=tuple(faults),
                           details={"learning": run.reason, "learned": False, "faults": faults, "camera": _camera_totals(run),
                                    "teach": _teach_dict(teaching, None)})
        if best is None:
            return self._refused(throw.base, PartFailure.LEARNING_FAILED, f"learning failed: {run.reason}",
                                 f"nothing to throw ({run.reason})", **not_learned)
        if not run.converged:
            wild = self._wild(best)
            if wild is not None:  # it would miss its nest: do not throw it into the parts already placed
                why = f"not thrown: learning did not converge ({run.reason}); {wild}"
                return self._refused(throw.base, PartFailure.NOT_THROWN, why, why, **not_learned)
            self.logger.event("warning", "learning", f"#{throw.goal.order} {throw.goal.part}: {run.reason}; throwing "
                                                     f"trial {best.index}'s plan"
                                                     + ("" if best.clean else " (its grasp was lost: no trial kept it)"))
        return None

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
        """Every trial in order: its cycle (or its failed plan, or its misloaded parts), /learning, a warning per issue."""
        goal = throw.goal
        thrown = iter(thrower.thrown)  # one per trial that threw (or tried to), with what the camera made of it
        frame = f"teach/{goal.order}" if self.conveyor is not None else f"part/{goal.order}"
        for trial in run.trials:
            label = f"trial {trial.index}"
            if trial.observation is None:  # the plan failed: nothing was thrown
                self.logger.failed_plan(order=goal.order, label=label, part=throw.part, model=throw.model, plan=trial.plan,
                                        virtual_goal=trial.virtual_goal)
            else:
                t = next(thrown)
                loads = t.loads
                for bad in loads[:-1] if not isinstance(t, Misloaded) else loads:
                    self._log_misload(goal, throw.part, label, frame, bad)
                if not isinstance(t, Misloaded):
                    self.wall_sim += t.record.wall_time_s + sum(x.wall_time_s for x in loads)
                    self.logger.throw(order=goal.order, label=label, part=throw.part, body=throw.body, model=throw.model,
                                      plan=trial.plan, command=t.command, record=t.record, frames_seen=t.frames, fit=t.fit,
                                      true_z=trial.observation.true, virtual_goal=trial.virtual_goal, placed=(),
                                      load=loads[-1] if loads else None, frame=frame,
                                      events=_cycle_events(goal, label, t.record, loads[-1] if loads else None))
            self.logger.json("/learning", "cell.LearningTrial", _trial_dict(goal, trial, run))
            for issue in trial.issues:
                self.logger.event("warning", "learning", f"#{goal.order} {goal.part} {label}: {issue}")
            self.progress("trial", goal=goal, trial=trial)

    def _log_misload(self, goal, part, label, frame, load) -> None:
        self.wall_sim += load.wall_time_s
        self.logger.loading(order=goal.order, label=label, part=part, load=load, frame=frame,
                            events=[(load.duration, "warning", "loading", f"#{goal.order} {goal.part} {label}: misloaded, "
                                                                          f"{load.detail}; taken away")])

    # ------------------------------------------------------------------ produce
    def produce_all(self, goals) -> None:
        """Production: every goal's part from the conveyor, in order, on the run's clock."""
        t0 = self.clock
        if self.conveyor is not None:
            times = arrival_times(self.job, self.conveyor, len(goals))
            for g, a in zip(goals, times):
                self.queue.arrivals[g.order] = t0 + a
            self.logger.belt = BeltView(self.queue, self._waiting_pose, self._entity, lambda o: self.compiled.goals[o - 1].part)
            self.logger.event("info", "production", f"production: {len(goals)} parts at {self.conveyor.rate_per_min:g}/min, "
                                                    f"buffer {self.conveyor.buffer}")
        overflow = None
        for goal in goals:
            if overflow is None and self.conveyor is not None:
                overflow = self._overflow(goal)
                if overflow is not None:
                    self.logger.event("error", "conveyor", overflow)
            if overflow is not None:
                outcome = PartOutcome(order=goal.order, part=goal.part, target=self.taught[goal.order].throw.base["target"],
                                      success=False, trials=self.taught[goal.order].teaching.trials
                                      if self.taught[goal.order].teaching else 0, capture=self.capture,
                                      reason=f"not produced: {overflow}", failure=PartFailure.CONVEYOR_OVERFLOW)
            else:
                outcome = self.produce(goal)
            self.outcomes[goal.order] = outcome
            self.logger.goal_done(outcome)
            self.progress("done", goal=goal, outcome=outcome)
        if self.conveyor is not None:
            self.throughput = self._throughput(t0, overflow)

    def _waiting_pose(self, order: int, place: int) -> scene3d.WorldPose:
        throw = self.taught[order].throw
        return waiting_pose(self.conveyor, throw.model.part, throw.body.R_AP, place)

    def _entity(self, order: int):
        part = self.taught[order].throw.part
        v, f = scene3d.part_mesh(part)
        return fx.entity(0, f"part/{order}", f"part/{order}", meshes=[fx.triangles(v, f, scene3d.PART)], frame_locked=True,
                         metadata={"part": part.name, "order": order})

    def _overflow(self, goal) -> str | None:
        """The queue's error if parts pile up beyond the buffer before ``goal``'s part can be taken (else None)."""
        t_take = max(self.clock, self.queue.arrivals[goal.order])
        waiting = [o for o, a in self.queue.arrivals.items() if a <= t_take and o >= goal.order]
        for k, o in enumerate(sorted(waiting, key=lambda o: self.queue.arrivals[o])):
            a = self.queue.arrivals[o]
            if a < t_take and k + 1 > self.conveyor.buffer and self.cycles:  # k + 1 waiting when it arrived
                rate = self._arrival_rate()
                return overflow_message(k + 1, self.conveyor.buffer, a, rate, self.cycles)
        return None

    def _arrival_rate(self) -> float:
        times = sorted(self.queue.arrivals.values())
        return 60.0 * (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 and times[-1] > times[0] \
            else self.conveyor.rate_per_min

    def produce(self, goal: ThrowGoal) -> PartOutcome:
        """One part's production cycle: wait for it at the belt's end, load it, throw it into the cell, judge it."""
        taught = self.taught[goal.order]
        throw = taught.throw
        self.logger.event("info", "throw", f"#{goal.order} {goal.part} → {throw.base['target'] or 'no target'}: start")
        arrival = self.queue.arrivals.get(goal.order, self.clock)
        arrival_ns = int(round(arrival * 1e9))
        if self.conveyor is not None and self.logger.clock < arrival_ns:
            self.logger.wait(arrival_ns)
        # the clock counts whole ns: a part the arm waited for is taken as it arrives, not 1e-15 s later (in the queue)
        start = arrival if self.logger.clock <= arrival_ns else self.clock
        if taught.refused is not None:
            self.queue.taken[goal.order] = start  # taken off the belt, never loaded
            return taught.refused
        target_name, targets, target_nominal = self.target_of(goal)
        if self.job.data.sort is None and target_nominal is None:
            self.queue.taken[goal.order] = start
            why = f"its target {target_name} was not placed"
            return self._refused(throw.base, PartFailure.TARGET_NOT_PLACED, why, why, trials=taught.teaching.trials)
        plan, chosen = self._production_plan(goal, taught)
        if plan is None or not plan.feasible:
            self.queue.taken[goal.order] = start
            why = f"cannot plan the predicted virtual goal: {None if plan is None else plan.reason}"
            return self._refused(throw.base, PartFailure.LEARNING_FAILED, why, why, trials=taught.teaching.trials)
        plant, runner = self._plant_for(throw, dynamic=self.capture == "physics", placed=True)
        try:
            return self._production(throw, taught, plan, chosen, plant, runner, targets, target_nominal, arrival, start)
        finally:
            if runner is not None:
                self.arm_theta = runner.theta
            plant.close()

    def _production_plan(self, goal, taught):
        """(the plan production throws, what it comes from: the trial's index, or None for the predicted goal)."""
        teaching = taught.teaching
        if teaching.run is not None:
            best = _production_trial(teaching.run)
            return best.plan, best
        return teaching.plan, None

    def _production(self, throw, taught, plan, best, plant, runner, targets, target_nominal, arrival, start) -> PartOutcome:
        goal, log = throw.goal, self.logger
        teaching = taught.teaching
        run = teaching.run
        faults = _learning_faults(run) if run is not None else []
        command = command_from_plan(plan, throw.model, plan.release.flight_time + self.settle)
        cycle, load = None, None
        self.queue.taken[goal.order] = start
        if runner is not None:
            load = runner.load(command.radius, (goal.order, 10**6))
            self.wall_sim += load.wall_time_s
            if load.misloaded:
                why = f"misloaded: {load.detail}"
                log.loading(order=goal.order, label="production", part=throw.part, load=load,
                            events=[(load.duration, "error", "loading", f"#{goal.order} {goal.part}: {why}; not thrown")])
                self._cycle_done(goal, arrival, start, {"load": load.duration}, misloaded=True)
                return PartOutcome(**throw.base, success=False, trials=teaching.trials, reason=why,
                                   failure=PartFailure.MISLOADED, faults=tuple(faults),
                                   details={"loading": _load_dict(load), "faults": faults})
            rest = RestStop(self.tol.rest_speed, 2 * REST_WINDOW_S, plan.release.flight_time)
            cycle = runner.cycle(plan, command, load, rest=rest)
        plant.world.contents = self.contents(dynamic=self.capture == "physics")
        prod = run_production(plant.world, command, targets, self.capture, cycle=cycle)
        if runner is not None:
            runner.ran(prod.trial)
        self.wall_sim += prod.trial.wall_time_s
        goal_pose = scene3d.goal_pose_world(goal.x, goal.y, goal.phi, throw.part.pose(goal.resting_pose))
        expected = self._expected(targets, target_nominal, prod, goal_pose)
        landing = judge(prod, f"#{goal.order} {goal.part}", targets, expected, throw.body.R_AP, self.tol)
        rng = np.random.default_rng([self.options.seed, goal.order, 0])
        frames_seen, fit = plant.measure(prod.trial, plan.release.flight_time, rng)
        virtual = best.virtual_goal if best is not None else teaching.start
        first_error = None
        if fit.ok:
            measured = fit.z.copy()
            measured[2] += 2 * np.pi * np.round((plan.goal[2] - measured[2]) / (2 * np.pi))
            if prod.trial.grasp.state == "held":  # production throws teach the goals after them too
                self.teacher.add(virtual, measured, fit.z_std, goal=throw.z_goal)
            first_error = GoalError.between(throw.z_goal, measured) if teaching.skipped else None
        events = _cycle_events(goal, "production", prod.trial, load, landing)
        log.throw(order=goal.order, label="production", part=throw.part, body=throw.body, model=throw.model, plan=plan,
                  command=command, record=prod.trial, frames_seen=frames_seen, fit=fit,
                  true_z=prod.trial.goal_state(plan.release.flight_time), virtual_goal=virtual,
                  placed=[(p.part, p.pose) for p in self.placed], contacts=landing.contacts, load=load, events=events)
        if load is not None:
            self._cycle_done(goal, arrival, start, CycleTimes.of(load, prod.trial).phases(), misloaded=False,
                             end=start + CycleTimes.of(load, prod.trial).end)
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
        learned = run.converged if run is not None else True
        details = {"learning": run.reason if run is not None else "no trial needed: the carried-over prediction lands it",
                   "learned": learned, "thrown_trial": best.index if best is not None else None,
                   "thrown_trial_clean": best.clean if best is not None else None, "production_grasp": grasp.state,
                   "rest_speed_mps": landing.rest_speed, "tilt_deg": math.degrees(landing.tilt),
                   "landed_after_release_s": finite_or_none(landing.landed_at), "contacts": list(landing.contacts),
                   "captured_at_s": finite_or_none(prod.captured_at), "faults": faults,
                   "camera": _camera_totals(run) if run is not None else _camera_totals(None),
                   "teach": _teach_dict(teaching, first_error)}
        if load is not None:
            details["loading"] = _load_dict(load)
        return PartOutcome(**throw.base, success=landing.ok, trials=teaching.trials, position_error=landing.position_error,
                           angle_error=landing.angle_error, collision=landing.collision, reason=landing.reason,
                           failure=landing.failure, learned=learned, details=details, faults=tuple(faults))

    def _cycle_done(self, goal, arrival: float, start: float, phases: dict, misloaded: bool, end: float | None = None) -> None:
        phases = {"wait": max(start - arrival, 0.0), **phases}
        end = start + sum(v for k, v in phases.items() if k != "wait") if end is None else end
        self.cycles.append(PartCycle(goal.order, goal.part, arrival, start, end, phases, misloaded))
        self.logger.json("/cycle", "cell.Cycle", self.cycles[-1].to_dict(), int(round(end * 1e9)))

    def _throughput(self, t0: float, overflow: str | None) -> Throughput:
        end = max([c.end for c in self.cycles], default=t0)
        longest, at = self.queue.longest()
        placed = sum(o.success for o in self.outcomes.values())
        by_feed = self._arrival_rate() if feed_sets_arrivals(self.job) else None
        return Throughput(tuple(self.cycles), self.conveyor.rate_per_min, self.conveyor.buffer, self.teach_end, t0, end,
                          longest, at, placed, overflow, by_feed)

    def _expected(self, targets, target_nominal, prod, goal_pose: scene3d.WorldPose) -> scene3d.WorldPose:
        """Where the part counts as placed: its goal, or for a mate its place on the target as the target lies now."""
        name = next(iter(targets), None)
        if target_nominal is None or name not in prod.placed_after:
            return goal_pose
        p, R = prod.placed_after[name]
        target_actual = scene3d.WorldPose(p, R)
        return target_actual.compose(target_nominal.inverse().compose(goal_pose))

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


def _cycle_events(goal, label: str, record, load, landing=None) -> list[tuple[float, str, str, str]]:
    """The phases of a cycle as /events lines: (s on the record's clock from the loading's start, level, name, text)."""
    who = f"#{goal.order} {goal.part} {label}"
    t0 = 0.0 if load is None else load.duration
    out = []
    if load is not None:
        out.append((0.0, "info", "loading", f"{who}: the carrier takes it from the belt's end"))
        out.append((t0, "info", "loading", f"{who}: loaded ({load.detail})"))
    for name, start, _ in record.phases:
        if name in ("carry", "return"):
            out.append((t0 + start, "info", name, f"{who}: {name}"))
    out.append((t0 + record.release_time, "info", "release", f"{who}: released"))
    if landing is not None and np.isfinite(landing.landed_at):
        out.append((t0 + record.release_time + landing.landed_at, "info", "landing", f"{who}: landed on its target"))
    return out


def _load_dict(load) -> dict:
    return {"misloaded": bool(load.misloaded), "offset_mm": float(load.distance * 1e3),
            "along_mm": float(load.offset[0] * 1e3), "off_mm": float(load.offset[1] * 1e3),
            "turned_deg": float(math.degrees(load.offset[2])), "detail": load.detail}


def _teach_dict(teaching, first_error) -> dict:
    p = teaching.prediction
    out = {"trials": teaching.trials, "skipped": teaching.skipped, "started": teaching.started, "predicted_from": p.points,
           "correction": state_dict(p.mean) if p.points else None, "correction_std": state_dict(p.std) if p.points else None}
    if teaching.run is not None and teaching.run.trials and teaching.run.trials[0].error_measured is not None:
        out["first_error"] = error_dict(teaching.run.trials[0].error_measured)
    elif first_error is not None:
        out["first_error"] = error_dict(first_error)
    return out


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
    """Frames seen, lost and disturbed, markers seen and outliers rejected, over the learning trials (None: none)."""
    totals = {"frames": 0, "dropped": 0, "markers": 0, "outliers": 0, "disturbed_frames": 0}
    for t in run.trials if run is not None else ():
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

"""What a run writes to its log, on one simulated clock: the cell, every cycle, learning, verdicts, events.

The run's clock is the cell's: the teach phase's trial cycles one after
another, then production, each part's cycle starting when it has reached
the belt's end and the arm is free (:mod:`cell.run.orchestrate` decides when).
A cycle is two plant episodes laid end to end on the clock — the loading
(the carrier takes the part from the belt onto the arm waiting at the load
pose) and the throw's (carry, rest at θ_0, throw, brake, return) — and
while the arm waits for a part it holds the load pose (``wait``). So
``/arm/state`` and ``/tf`` show the arm moving continuously through every
phase (``phase``: wait, load, carry, dwell, motion, brake, return, hold; a
learning trial of ``cell throw`` is still settle, motion, brake). Within a
segment each channel is written in time order, so no channel's time ever
goes backwards.

Parts waiting in line at the belt's end (:class:`BeltView`) are in the
scene from their arrival: ``/scene/parts`` gains them when they arrive,
``/tf`` places them at their place in line at every instant.

**The scene at any time.** A viewer that seeks (Foxglove, Lichtblick) clears
its 3-D scene and shows the latest message of each topic at or before the
new time (``getBackfillMessages``: one message per topic, read backwards
from the seek time), plus every transform up to it (``/tf`` is preloaded).
So the scene is split by how it changes, and every message of a scene topic
is that topic's whole state (a delete-all, then every entity), the same
whether it is reached by playing or by seeking: ``/scene/cell`` (pallets,
conveyor, obstacles, fixtures) once at t = 0 — the latest message of its
topic at every t, never re-sent; ``/scene/arm`` per throw (the arm's plates
for that throw's placement); ``/scene/parts`` whenever a part enters or
leaves the cell; ``/scene/flights`` as a throw's flights are known. Bodies
that move are ``frame_locked`` to their frame (``arm``, ``part/<n>``,
``fixture/<name>``), and every ``/tf`` message carries every frame, so even
the latest ``/tf`` message alone places everything. Topics:

=====================  ========================  ==========================================
/scene/cell            foxglove.SceneUpdate      pallets, conveyor, obstacles, fixtures (t = 0)
/scene/arm             foxglove.SceneUpdate      the arm of the current throw (frame ``arm``)
/scene/parts           foxglove.SceneUpdate      every part in the cell and on the belt (``part/<n>``; a trial's ``teach/<n>``)
/scene/flights         foxglove.SceneUpdate      this throw's planned / fitted / true flights, production flights
/tf                    foxglove.FrameTransforms  world → arm, part/<n>, teach/<n>, fixture/<name>, camera: all in every message
/events                foxglove.Log              phases, arrivals, loading, release, landing, verdicts, warnings
/camera/image          foxglove.CompressedImage  the camera's view (JPEG), ``image_rate_hz``
/arm/state             cell.ArmState             θ, θ̇, τ, θ_ref, θ̇_ref, τ limit, every plant step
/arm/grasp             cell.Grasp                N, M_A, M_B and grasp margins: nominal model vs plant contacts
/plan                  cell.Plan                 each plan (samples, margins, release, certificate)
/camera/markers        cell.CameraFrame          marker observations
/camera/fit            cell.CameraFit            the ballistic fit and measured goal state
/learning              cell.LearningTrial        per trial: virtual goal, measured, true, errors
/job/goals             cell.CompiledGoal         compiled goals, ẏ windows and why
/contacts              cell.Contact              contacts of the thrown part after release
/cycle                 cell.Cycle                each part's cycle: its phases on the run clock
/outcome               cell.PartOutcome          the verdict per part;  /summary  cell.RunSummary
=====================  ========================  ==========================================
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cell.json_numbers import finite_or_none as _num
from cell.learn.virtual_goal import state_dict as _z
from cell.log import foxglove as fx
from cell.model import frames
from cell.model.flight import flight_states
from cell.plan.output import plan_to_dict
from cell.sim.part import marker_positions

from . import scene3d
from .render import Renderer, arm_polygon

GAP_S = 0.2  # s of run clock between two throws of `cell throw`-style segments (a run's cycles follow on directly)
WAIT_HZ = 50.0  # /arm/state and /tf while the arm waits at the load pose
TF_EVERY = 8  # plant steps between frame transforms (250 Hz at 0.5 ms)
GRASP_EVERY = 4  # plant steps between grasp samples (500 Hz)
SCENE_CELL, SCENE_ARM, SCENE_PARTS, SCENE_FLIGHTS = "/scene/cell", "/scene/arm", "/scene/parts", "/scene/flights"
PLANNED, FITTED, TRUE = (0.2, 0.4, 1.0, 1.0), (0.1, 0.7, 0.2, 1.0), (0.9, 0.3, 0.1, 0.8)  # flight colours


def _coefs(c) -> list[float] | None:
    """A fit's coefficients, or None (left out) when the fit has none."""
    c = np.asarray(c, float)
    return c.tolist() if c.size and np.all(np.isfinite(c)) else None


def plan_payload(plan, model) -> dict:
    """The plan as /plan carries it: the `cell plan --json` object with its lists of optional numbers as objects."""
    d = plan_to_dict(plan, model, wall_clock=False)
    d["solver"]["start_objectives"] = [{"objective": v} for v in d["solver"]["start_objectives"]]
    if "start_search" in d:
        s = d["start_search"]
        d["start_search"] = [{"theta": t, "objective": v} for t, v in zip(s["theta"], s["objective"])]
    return d


def goal_payload(g: dict) -> dict:
    """A compiled goal as /job/goals carries it: the `cell compile --json` goal, its windows as {lo, hi} objects."""
    out = {k: v for k, v in g.items() if k not in ("ydot_window", "ydot_window_bounds", "arm_ydot_window", "bounded_by")}
    out["ydot_window"] = [{"lo": lo, "hi": hi, "below": below, "above": above}
                          for (lo, hi), (below, above) in zip(g["ydot_window"], g["ydot_window_bounds"])]
    out["arm_ydot_window"] = [{"lo": lo, "hi": hi} for lo, hi in g["arm_ydot_window"]]
    if len(g["bounded_by"]) == 2:
        out["bounded_by"] = {"below": g["bounded_by"][0], "above": g["bounded_by"][1]}
    return out


ARM_PHASES = {"settle": "settle", "carry": "carry", "dwell": "dwell", "throw": "motion", "brake": "brake", "return": "return"}


@dataclass(eq=False)
class BeltView:
    """What the log shows of the belt's end: the queue (:class:`cell.run.conveyor.Queue`, times [s] on the run
    clock), where a waiting part lies (``pose(order, place in line)``) and its scene entity (``entity(order)``)."""

    queue: object
    pose: Callable
    entity: Callable
    name: Callable
    announced: set = None

    def __post_init__(self) -> None:
        self.announced = set()

    def frames(self, t_s: float) -> dict:
        """child frame → (parent, p, q) of every part waiting at ``t_s``."""
        out = {}
        for place, order in enumerate(self.queue.waiting(t_s)):
            where = self.pose(order, place)
            out[f"part/{order}"] = ("world", where.p, where.quat)
        return out

    def arriving(self, t_s: float) -> list[tuple[float, int]]:
        """(arrival [s], order) of the parts arrived by ``t_s`` and not announced yet, in time order."""
        due = [(a, o) for o, a in self.queue.arrivals.items() if a <= t_s + 1e-12 and o not in self.announced]
        return sorted(due)


class RunLogger:
    """Writes a run to a :class:`cell.log.McapLog`; keeps the run's clock and the time spent logging and rendering."""

    def __init__(self, log, spec, images: bool, image_rate_hz: float = 25.0):
        self.log, self.spec = log, spec
        self.images, self.image_rate = images, image_rate_hz
        self.clock = 0  # ns
        self.wall_log = 0.0
        self.wall_render = 0.0
        self.renderer: Renderer | None = None
        self._frames_now: dict[str, object] = {}  # child frame → its latest FrameTransform: every /tf carries all
        self._parts: dict[int, object] = {}  # order → the part's entity, for every part in the cell
        self._produced: set[int] = set()  # orders thrown for real (they stay where they land)
        self._kept_flights: dict[int, object] = {}  # order → the true flight of its production throw
        self._flights: dict[str, object] = {}  # this throw's flights by kind
        self.belt: BeltView | None = None  # the parts waiting at the belt's end (production)
        self._teach: dict[int, object] = {}  # order → the entity of the part of a learning trial under way
        self.theta = None  # the arm's angle at the end of the last segment (held while it waits)

    # ------------------------------------------------------------------ basics
    def event(self, level: str, name: str, text: str) -> None:
        w = time.perf_counter()
        self.log.write_proto("/events", fx.log_event(self.clock, level, name, text), self.clock)
        self.wall_log += time.perf_counter() - w

    def json(self, topic: str, schema: str, payload: dict, t_ns: int | None = None) -> None:
        w = time.perf_counter()
        self.log.write_json(topic, schema, payload, self.clock if t_ns is None else t_ns)
        self.wall_log += time.perf_counter() - w

    def _tf(self, t_ns: int, **moved) -> None:
        """One /tf message at ``t_ns`` with every frame, after setting ``moved`` (child → (parent, p, q)).

        A frame that did not move keeps the transform (and the time) it was last set with.
        """
        if self.belt is not None:
            moved = {**self.belt.frames(t_ns * 1e-9), **moved}
        update = fx.frame_transforms(t_ns, [(parent, child, p, q) for child, (parent, p, q) in moved.items()])
        self._frames_now.update((tr.child_frame_id, tr) for tr in update.transforms)
        self.log.write_proto("/tf", fx.frame_transforms_of(self._frames_now.values()), t_ns)

    def _scene(self, topic: str, entities, t_ns: int) -> None:
        """The whole state of one scene topic: delete what it showed, then every entity it shows now."""
        self.log.write_proto(topic, fx.scene_update(entities, clear=True, t_ns=t_ns), t_ns)

    def _parts_state(self, t_ns: int) -> None:
        """/scene/parts: every part in the cell, on the belt or on the arm (a learning trial's part too)."""
        self._scene(SCENE_PARTS, list(self._parts.values()) + list(self._teach.values()), t_ns)

    def _announce(self, t_ns: int, events: list) -> None:
        """The parts that reached the belt's end by ``t_ns`` enter the scene, each at its arrival; ``events``
        collects their /events lines (written with the segment's, in time order)."""
        if self.belt is None:
            return
        for a, order in self.belt.arriving(t_ns * 1e-9):
            self.belt.announced.add(order)
            a_ns = int(round(a * 1e9))
            self._parts[order] = self.belt.entity(order)
            self._parts_state(a_ns)
            events.append((a_ns, "info", "arrival", f"#{order} {self.belt.name(order)}: at the belt's end "
                                                    f"({self.belt.queue.length(a)} waiting)"))

    def _events(self, events) -> None:
        for t_ns, level, name, text in sorted(events, key=lambda e: e[0]):
            self.log.write_proto("/events", fx.log_event(t_ns, level, name, text), t_ns)

    def wait(self, until_ns: int) -> None:
        """The arm holds the load pose from the clock to ``until_ns`` (waiting for a part); parts arrive meanwhile."""
        w = time.perf_counter()
        start = self.clock
        events: list = []
        step = int(round(1e9 / WAIT_HZ))
        theta = float(self.theta) if self.theta is not None else 0.0
        q = frames.quaternion_from_matrix(frames.rotation_world(theta))
        peak = float(self.spec.arm.torque_curve(0.0))
        for t_ns in range(start, until_ns, step):
            self._announce(t_ns, events)
            self.log.write_json("/arm/state", "cell.ArmState", {"throw": "wait", "phase": "wait", "theta": theta,
                                                                "theta_dot": 0.0, "tau": 0.0, "tau_limit": peak,
                                                                "tau_friction": 0.0}, t_ns)
            self._tf(t_ns, arm=("world", (0.0, 0.0, 0.0), q))
        self._announce(until_ns, events)
        self._events(events)
        self.clock = max(self.clock, until_ns)
        self.wall_log += time.perf_counter() - w

    # ------------------------------------------------------------------ the cell
    def cell(self, statics, fixtures) -> None:
        """The static cell at t = 0: ``statics`` (StaticBody), ``fixtures`` (name, part spec, WorldPose)."""
        w = time.perf_counter()
        entities, polygons = [], []
        colours = {"pallet": scene3d.WOOD, "obstacle": scene3d.STEEL, "conveyor": scene3d.DARK}
        for body in statics:
            rgba = colours.get(body.kind, scene3d.STEEL)
            cubes = [fx.cube(b.center, b.quat, [2 * h for h in b.half_extents], rgba) for b in body.boxes]
            entities.append(fx.entity(0, "world", f"{body.kind}/{body.name}", cubes=cubes, metadata={"kind": body.kind}))
        frames_at_0 = {"camera": ("world", (0.0, -1.5, 0.1), frames.quaternion_from_matrix(
            np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])))}
        for name, part, where in fixtures:
            v, f = scene3d.part_mesh(part)
            entities.append(fx.entity(0, f"fixture/{name}", f"fixture/{name}", meshes=[fx.triangles(v, f, scene3d.FIXTURE)],
                                      frame_locked=True, metadata={"kind": "fixture", "part": part.name}))
            frames_at_0[f"fixture/{name}"] = ("world", where.p, where.quat)
        self._tf(0, **frames_at_0)
        self._scene(SCENE_CELL, entities, 0)
        self.wall_log += time.perf_counter() - w
        if self.images:
            for body in statics:
                for b in body.boxes:
                    polygons.append((_box_outline(b), colours.get(body.kind, scene3d.STEEL)))
            self.renderer = Renderer(polygons)
            self._fixtures = [(part, where.p, where.R, scene3d.FIXTURE) for name, part, where in fixtures]

    def goals(self, compiled, goal_dicts) -> None:
        for g in goal_dicts:
            self.json("/job/goals", "cell.CompiledGoal", goal_payload(g))

    def goal_done(self, outcome) -> None:
        """A goal is over: a part never thrown for real leaves the cell (its trials were put back on the arm)."""
        if outcome.order in self._parts and outcome.order not in self._produced:
            w = time.perf_counter()
            del self._parts[outcome.order]
            self._scene(SCENE_PARTS, list(self._parts.values()), self.clock)
            self.wall_log += time.perf_counter() - w

    # ------------------------------------------------------------------ a throw
    def throw(self, *, order, label, part, body, model, plan, command, record, frames_seen=None, fit=None,
              true_z=None, virtual_goal=None, placed=(), contacts=(), load=None, frame=None, events=()) -> None:
        """One throw's segment from the clock on: its loading (``load``, a :class:`~cell.sim.loading.LoadRecord`,
        when the cell has a conveyor), then plan, arm, grasp, frames, camera, images, contacts; the clock moves on
        to the segment's end. ``frame``: the part's frame (``part/<order>``, or a trial's ``teach/<order>``);
        ``events``: (s from the segment's start — its loading's —, level, name, text) to log at those instants."""
        w = time.perf_counter()
        t_start = self.clock
        frame = frame or f"part/{order}"
        who = {"part": part.name, "order": order, "throw": label}
        if frame.startswith("teach/"):  # a learning trial's part: in the scene while its cycle lasts
            v, f = scene3d.part_mesh(part)
            self._teach[order] = fx.entity(0, frame, frame, meshes=[fx.triangles(v, f, scene3d.TEACH)], frame_locked=True,
                                           metadata={"part": part.name, "order": order, "throw": label})
        t0 = load_end_ns(t_start, load)
        dt = record.time_step
        ns = lambda t: t0 + int(round(float(t) * 1e9))  # noqa: E731 (plant clock → run clock)
        self._scene_for_throw(order, part, record, plan, model, t0, frame, t_start)
        self.log.write_json("/plan", "cell.Plan", {**who, "virtual_goal": _z(virtual_goal), "plan": plan_payload(plan, model)},
                            t_start)
        if load is not None:
            self._load(who, frame, load, t_start)
        self._arm(who, record, command, ns)
        self._grasp(who, record, command, model, ns)
        self._frames(frame, record, ns)
        if frames_seen is not None:
            rejected = fit.rejected if fit is not None and fit.rejected is not None else ()
            for i, (t_after, pts) in enumerate(zip(frames_seen.t, frames_seen.points)):
                outliers = np.flatnonzero(rejected[i]).tolist() if len(rejected) else []  # markers the fit rejected
                points = [{"x": x, "y": y} for x, y in pts.tolist()]
                self.log.write_json("/camera/markers", "cell.CameraFrame",
                                    {**who, "t_after_release": float(t_after), "points": points, "outliers": outliers},
                                    ns(record.release_time + t_after))
        t_fit = record.release_time + plan.release.flight_time
        if fit is not None:
            self._fit(who, order, fit, frames_seen, true_z, ns(t_fit))
        self._true_flight(order, label, record, ns(record.t[-1]))
        for c in contacts:
            self.log.write_json("/contacts", "cell.Contact", {**who, **c}, ns(record.release_time + c["start_after_release"]))
        end = ns(record.t[-1] + dt)
        timed = [(t_start + int(round(t * 1e9)), level, name, text) for t, level, name, text in events]
        self._announce(end, timed)
        self._events(timed)
        if order in self._teach:  # the trial's part is taken away at the end of its cycle
            del self._teach[order]
            self._parts_state(end)
        self.wall_log += time.perf_counter() - w
        if self.images and self.renderer is not None:
            self._images(order, label, part, body, record, placed, ns)
        self.theta = float(record.theta[-1])
        self.clock = segment_end_ns(t_start, record, load)

    def loading(self, *, order, label, part, load, frame=None, events=()) -> None:
        """A loading alone (a part that was misloaded and taken away): from the clock on; the clock moves on."""
        w = time.perf_counter()
        t0 = self.clock
        frame = frame or f"part/{order}"
        self._load({"part": part.name, "order": order, "throw": label}, frame, load, t0)
        end = load_end_ns(t0, load)
        timed = [(t0 + int(round(t * 1e9)), level, name, text) for t, level, name, text in events]
        self._announce(end, timed)
        self._events(timed)
        self.theta = float(load.theta[-1])
        self.clock = end
        self.wall_log += time.perf_counter() - w

    def _load(self, who, frame, load, t0) -> None:
        """The loading: the arm holding the load pose, the part from the belt's end onto the plate."""
        ns = lambda t: t0 + int(round(float(t) * 1e9))  # noqa: E731
        limit = self.spec.arm.torque_curve(np.abs(load.theta_dot))
        theta, theta_dot, tau, lim = (a.tolist() for a in (load.theta, load.theta_dot, load.tau, np.asarray(limit, float)))
        for k in range(load.t.size):
            self.log.write_json("/arm/state", "cell.ArmState", {**who, "phase": "load", "theta": theta[k],
                                                                "theta_dot": theta_dot[k], "tau": tau[k],
                                                                "tau_limit": lim[k], "tau_friction": 0.0}, ns(load.t[k]))
        for k in range(0, load.t.size, TF_EVERY):
            arm_q = frames.quaternion_from_matrix(frames.rotation_world(float(load.theta[k])))
            part_q = frames.quaternion_from_matrix(load.R_WP[k])
            self._tf(ns(load.t[k]), arm=("world", (0.0, 0.0, 0.0), arm_q), **{frame: ("world", load.position_W[k], part_q)})

    def failed_plan(self, *, order, label, part, model, plan, virtual_goal) -> None:
        """A trial whose plan failed (nothing thrown): its plan, with the reason, at the current clock."""
        who = {"part": part.name, "order": order, "throw": label}
        w = time.perf_counter()
        payload = {**who, "virtual_goal": _z(virtual_goal), "plan": plan_payload(plan, model)}
        self.log.write_json("/plan", "cell.Plan", payload, self.clock)
        self.wall_log += time.perf_counter() - w

    def _scene_for_throw(self, order, part, record, plan, model, t0, frame, t_start) -> None:
        boxes = scene3d.arm_boxes(self.spec, record.placement)
        arm = fx.entity(t_start, "arm", "arm", cubes=[fx.cube(c, fx.IDENTITY, s, rgba) for c, s, rgba in boxes], frame_locked=True)
        self._scene(SCENE_ARM, [arm], t_start)  # the plate is set to the throw's radius while the arm waits
        if frame.startswith("teach/"):
            self._parts_state(t_start)
        elif order not in self._parts:
            v, f = scene3d.part_mesh(part)
            self._parts[order] = fx.entity(0, frame, frame, meshes=[fx.triangles(v, f, scene3d.PART)],
                                           frame_locked=True, metadata={"part": part.name, "order": order})
            self._parts_state(t_start)
        rel = plan.release
        t = np.linspace(0.0, rel.flight_time, 60)
        states = flight_states([rel.theta, rel.theta_dot, rel.radius, rel.flight_time], model.d, model.gravity, t)
        self._flights = {"planned": fx.entity(t0, "world", f"flight/{order}/planned",
                                              lines=[fx.line_strip(frames.plane_to_world(states[:, :2]), PLANNED)])}
        self._scene_flights(order, t_start)

    def _scene_flights(self, order, t_ns) -> None:
        """This throw's flights and the production flights of the parts before it."""
        kept = [e for o, e in self._kept_flights.items() if o != order]
        self._scene(SCENE_FLIGHTS, kept + list(self._flights.values()), t_ns)

    def _arm(self, who, record, command, ns) -> None:
        t = record.t
        tau_limit = self.spec.arm.torque_curve(np.abs(record.theta_dot))
        phase = _phases(record)
        th_ref = record.theta_ref
        if record.theta_dot_ref is not None:
            w_ref = record.theta_dot_ref
        else:  # a record without it: the plan's, at rest before the motion
            w_ref = np.where(t < record.motion_start - 1e-12, 0.0, command.reference(t - record.motion_start)[1])
            w_ref = np.where(np.isfinite(th_ref), w_ref, np.nan)
        has_ref = np.isfinite(th_ref).tolist()  # the reference ends at release (a cycle's return has one again)
        th_ref, w_ref = th_ref.tolist(), w_ref.tolist()
        theta, theta_dot, tau, tf, lim = (a.tolist() for a in (record.theta, record.theta_dot, record.tau,
                                                               record.tau_friction, np.asarray(tau_limit, float)))
        for k in range(t.size):
            state = {**who, "phase": phase[k], "theta": theta[k], "theta_dot": theta_dot[k], "tau": tau[k]}
            if has_ref[k]:
                state["theta_ref"], state["theta_dot_ref"] = th_ref[k], w_ref[k]
            state["tau_limit"], state["tau_friction"] = lim[k], tf[k]
            self.log.write_json("/arm/state", "cell.ArmState", state, ns(t[k]))

    def _grasp(self, who, record, command, model, ns) -> None:
        ks = np.arange(0, record.release_index, GRASP_EVERY)
        if ks.size == 0:
            return
        t = record.t[ks]
        th, w, a = command.reference(np.clip(t - record.motion_start, 0.0, None))
        w = np.where(t < record.motion_start, 0.0, w)
        a = np.where(t < record.motion_start, 0.0, a)
        q = model.quantities(command.radius, th, w, a)
        N = record.force_plate[ks]
        moment = record.moment_plate[ks] if record.moment_plate is not None else None
        res = model.part
        mg = res.mass * model.gravity
        scale = {"N": mg, "M_A": -mg * res.l_A, "M_B": mg * res.l_B}  # the planner's normalised slacks: > 0 holds
        for j, k in enumerate(ks):
            m_a = m_b = None
            if moment is not None:  # loads at A and B from the centre of pressure: M_A = −F_B (l_A + l_B), M_B = F_A (l_A + l_B)
                m_a, m_b = float(moment[j] - N[j] * res.l_A), float(N[j] * res.l_B + moment[j])
            model_q = {"N": float(q["N"][j]), "M_A": float(q["M_A"][j]), "M_B": float(q["M_B"][j])}
            plant_q = {"N": float(N[j]), "M_A": m_a, "M_B": m_b}
            self.log.write_json("/arm/grasp", "cell.Grasp", {
                **who, "N_model": model_q["N"], "M_A_model": model_q["M_A"], "M_B_model": model_q["M_B"],
                "N_plant": plant_q["N"], "M_A_plant": m_a, "M_B_plant": m_b,
                **{f"margin_{g}": model_q[g] / scale[g] for g in scale},
                **{f"margin_{g}_plant": None if plant_q[g] is None else plant_q[g] / scale[g] for g in scale}},
                ns(record.t[k]))

    def _frames(self, child, record, ns) -> None:
        for k in range(0, record.t.size, TF_EVERY):
            arm_q = frames.quaternion_from_matrix(frames.rotation_world(float(record.theta[k])))
            part_q = frames.quaternion_from_matrix(record.R_WP[k])
            self._tf(ns(record.t[k]), arm=("world", (0.0, 0.0, 0.0), arm_q), **{child: ("world", record.position_W[k], part_q)})

    def placed_frame(self, order, where) -> None:
        """The part's frame where it rests (published when it is placed, or moved by a later throw)."""
        w = time.perf_counter()
        self._tf(self.clock, **{f"part/{order}": ("world", where.p, where.quat)})
        self.wall_log += time.perf_counter() - w

    def _fit(self, who, order, fit, frames_seen, true_z, t_ns) -> None:
        self.log.write_json("/camera/fit", "cell.CameraFit", {
            **who, "ok": bool(fit.ok), "reason": fit.reason, "frames": int(fit.n_frames),
            "dropped": int(frames_seen.dropped if frames_seen is not None else 0),
            "measured": _z(fit.z), "measured_std": _z(fit.z_std), "true": _z(true_z),
            "coef_x": _coefs(fit.coef_x), "coef_y": _coefs(fit.coef_y),
            "coef_phi": _coefs(fit.coef_phi), "gravity_fit": _num(fit.gravity),
            "residual_m": _num(fit.residual_rms), "markers": int(fit.markers), "outliers": int(fit.outliers),
            "disturbed_frames": int(fit.disturbed_frames), "noise_m": _num(fit.noise)}, t_ns)
        if fit.ok and frames_seen is not None and frames_seen.t.size:
            t = np.linspace(float(frames_seen.t[0]), fit.flight_time, 40)
            pts = frames.plane_to_world(fit.pose_at(t)[:, :2])
            self._flights["fitted"] = fx.entity(t_ns, "world", f"flight/{order}/fitted", lines=[fx.line_strip(pts, FITTED)])
            self._scene_flights(order, t_ns)

    def _true_flight(self, order, label, record, t_ns) -> None:
        i = record.release_index
        pts = record.position_W[i::10]
        self._flights["true"] = fx.entity(t_ns, "world", f"flight/{order}/true", lines=[fx.line_strip(pts, TRUE, 0.001)])
        if label == "production":
            self._produced.add(order)
            self._kept_flights[order] = self._flights["true"]
        self._scene_flights(order, t_ns)

    def _images(self, order, label, part, body, record, placed, ns) -> None:
        w = time.perf_counter()
        layer = self.renderer.placed_layer(self._fixtures + [(p, q.p, q.R, scene3d.PART) for p, q in placed])
        arm = self.spec.arm
        rel_markers = marker_positions(body) - body.com
        period = max(int(round(1.0 / (self.image_rate * record.time_step))), 1)
        start = max(record.release_index - int(0.1 / record.time_step), 0)
        shots = []
        for k in range(start, record.t.size, period):
            poly_arm = arm_polygon(float(record.theta[k]), arm.plate_length, arm.plate_thickness, arm.pivot_offset)
            p, R = record.position_W[k], record.R_WP[k]
            outline = self.renderer.part_outline(part, p, R)
            markers = frames.world_to_plane(p + rel_markers @ R.T)
            t_after = record.t[k] - record.release_time
            shots.append((ns(record.t[k]), self.renderer.frame(layer, poly_arm, outline, markers,
                                                               f"#{order} {part.name} {label}  t = {t_after:+.3f} s")))
        self.wall_render += time.perf_counter() - w
        w = time.perf_counter()
        for t_ns, data in shots:
            self.log.write_proto("/camera/image", fx.image(t_ns, "camera", data, "jpeg"), t_ns)
        self.wall_log += time.perf_counter() - w


def load_end_ns(t0_ns: int, load) -> int:
    """The end [ns] of a loading (None: none) that starts at ``t0_ns``: where the throw's record starts."""
    return t0_ns if load is None else t0_ns + int(round(load.duration * 1e9))


def segment_end_ns(t0_ns: int, record, load=None) -> int:
    """The end [ns] of a throw's segment from ``t0_ns``: its loading, then its record (a segment without a
    loading, as a layout without a conveyor runs, is followed by a pause of ``GAP_S``)."""
    t0 = load_end_ns(t0_ns, load)
    if load is not None:
        return t0 + int(round(float(record.t[-1] + record.time_step) * 1e9))
    return t0 + int(round(float(record.t[-1] + record.time_step + GAP_S) * 1e9))


def _phases(record) -> list[str]:
    """The arm's phase at every step of a record (:data:`ARM_PHASES`; ``hold`` between and after them)."""
    out = np.full(record.t.size, "hold", dtype=object)
    for name, start, end in record.phases:
        out[(record.t >= start - 1e-12) & (record.t < end - 1e-12)] = ARM_PHASES.get(name, name)
    if not record.phases:  # a record without phases: rest before the motion, motion to the release, brake after
        out[:] = "brake"
        out[record.t < record.release_time - 1e-12] = "motion"
        out[record.t < record.motion_start - 1e-12] = "settle"
    return out.tolist()


def _box_outline(box) -> np.ndarray:
    """(4, 2) the plane outline of a world box whose local y is the plane normal."""
    R = frames.matrix_from_quaternion(np.asarray(box.quat))
    hx, _, hz = box.half_extents
    corners = np.array([[-hx, 0, -hz], [hx, 0, -hz], [hx, 0, hz], [-hx, 0, hz]])
    return frames.world_to_plane(np.asarray(box.center) + corners @ R.T)

"""One trial on the plant: place the part, track the plan, brake at release, let it fly, record the truth.

The controller is the paper's: a PD compensator on the joint plus the
nominal model's feed-forward torque (averaged over each step), at the plant
rate, its output clipped to the torque–speed curve |τ| ≤ ξ(|θ̇|). At the release instant t_t the arm
brakes at the limit until it stops, then holds. The joint's true friction
(viscous + Coulomb, :class:`~cell.sim.spec.JointFriction`) acts beside the
motor; the nominal model knows only its own viscous term.

The plant's clock starts when the part is put on the held arm; the motion
starts after ``settle_time`` (shifted by less than a step so that the release
instant falls exactly on a step).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cell.model import bspline, frames
from cell.model.forms import features

from .grasp import classify_grasp, separation
from .record import TrialRecord
from .world import ARM, INNER, OUTER, PLATE, World, pybullet


@dataclass(frozen=True, eq=False)
class ThrowCommand:
    """What the robot is told to do for one throw.

    Attributes
    ----------
    ctrl : (n+3,) rad — the joint trajectory's uniform cubic B-spline control points (eq 12).
    knot_dt : s — its knot spacing; the release is at t_t = n · knot_dt.
    radius : m — where the thin plate puts the part's CoM along the arm.
    feedforward : (7,) — the nominal joint torque τ_ff = feedforward · f(θ, θ̇, θ̈) [N m] over
        the motion features of :mod:`cell.model.forms` (eq 20 with the nominal model).
    record_after_release : s — how long to simulate after the release (≥ the flight time).
    """

    ctrl: np.ndarray
    knot_dt: float
    radius: float
    feedforward: np.ndarray
    record_after_release: float

    @property
    def release_time(self) -> float:
        """t_t [s] after the motion's start."""
        return (np.asarray(self.ctrl).size - 3) * self.knot_dt

    def reference(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """θ, θ̇, θ̈ of the plan at motion times t [s], clamped to [0, t_t]."""
        return bspline.evaluate(self.ctrl, self.knot_dt, np.clip(t, 0.0, self.release_time))


GAUSS_NODES = np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
GAUSS_WEIGHTS = np.array([5.0, 8.0, 5.0]) / 18.0  # on [−1, 1], halved: they sum to 1


def _reference(command: ThrowCommand, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """θ, θ̇, θ̈ of the reference at motion times t [s]: at rest at θ(0) before the start."""
    th, w, a = command.reference(t)
    before = np.asarray(t) < 0.0
    return th, np.where(before, 0.0, w), np.where(before, 0.0, a)


@dataclass(frozen=True, eq=False)
class JointMotion:
    """A motion the joint tracks around a throw (the carry, the return), on its own clock from 0 to ``duration``.

    ``evaluate(t)`` gives θ, θ̇, θ̈ (each (n,)) at times t (n,) [s], at rest at its ends outside [0, duration];
    ``feedforward`` (7,) is the nominal torque's form over the motion features, as for a throw.
    """

    duration: float
    evaluate: Callable
    feedforward: np.ndarray


@dataclass(frozen=True)
class RestStop:
    """End the record once the thrown part has moved slower than ``speed`` [m/s] for ``window`` [s], not before
    ``after_release`` [s] (a production throw: the cell's next cycle starts when the part rests)."""

    speed: float
    window: float
    after_release: float


@dataclass(frozen=True, eq=False)
class Cycle:
    """A throw as one cycle of a production cell.

    The arm starts at rest at ``load_angle`` with the part where its loading left it (``part_offset``:
    Δu [m], Δv [m], Δangle [rad] from its place on the plate), tracks ``carry`` to the throw's start angle,
    rests there ``settle_time`` (the plant's), throws and brakes; once it has stopped, and no sooner than
    ``return_delay`` [s] after the release (the part out of the arm's reach), it tracks
    ``plan_return(θ_stopped)`` back to the load pose and holds there.
    """

    load_angle: float
    carry: JointMotion
    plan_return: Callable[[float], JointMotion]
    return_delay: float = 0.0
    part_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rest: RestStop | None = None
    arm_start: float | None = None  # where the arm is when the cycle starts (None: at the load angle)


def _step_means(motion: JointMotion, t_start: np.ndarray, dt: float) -> np.ndarray:
    """The motion's nominal torque averaged over each step starting at ``t_start`` (n,) (3-point Gauss)."""
    nodes = t_start[:, None] + dt * (0.5 + 0.5 * GAUSS_NODES[None, :])
    tau = features(*motion.evaluate(nodes.ravel())) @ np.asarray(motion.feedforward, float)
    return tau.reshape(nodes.shape) @ GAUSS_WEIGHTS


class _Return:
    """The return of a cycle, planned once the arm has stopped: reference per step from ``start`` on."""

    def __init__(self, cycle: Cycle, theta_stopped: float, start: int, dt: float):
        self.motion = cycle.plan_return(theta_stopped)
        self.start = start
        n = int(math.ceil(self.motion.duration / dt - 1e-9))
        self.end = start + n  # first step after the return
        t = np.arange(n) * dt
        self.theta, self.theta_dot, _ = (np.asarray(v, float) for v in self.motion.evaluate(t))
        self.tau_ff = _step_means(self.motion, t, dt)
        self.hold = float(np.asarray(self.motion.evaluate(np.array([self.motion.duration]))[0])[0])
        self.hold_gravity = float(features(self.hold, 0.0, 0.0)[0] @ np.asarray(self.motion.feedforward, float))


def run_trial(world: World, command: ThrowCommand, on_step=None, cycle: Cycle | None = None) -> TrialRecord:
    """Simulate one throw in ``world`` and return its ground truth.

    ``on_step(k)``, if given, is called after each step k (e.g. to watch the
    part's contacts with the rest of a cell, :mod:`cell.sim.landing`).
    ``cycle``: the throw as a production cycle (carry before it, return after it); None: the part is put
    on the arm at rest at the throw's start angle.
    """
    wall0 = time.perf_counter()
    spec = world.spec
    dt = spec.sim.time_step
    t_t = command.release_time
    pre = 0.0 if cycle is None else cycle.carry.duration
    n_release = math.ceil((pre + spec.sim.settle_time + t_t) / dt - 1e-9)
    motion_start = n_release * dt - t_t
    n_start = math.ceil(motion_start / dt - 1e-9)
    n_total = n_release + math.ceil(command.record_after_release / dt - 1e-9) + 2

    t = np.arange(n_total) * dt
    th_r, w_r, _ = _reference(command, t[:n_release] - motion_start)
    # feed-forward: the reference torque averaged over each step (3-point Gauss), so the
    # motion's start — between two steps — moves the applied impulse continuously
    nodes = t[:n_release, None] + dt * (0.5 + 0.5 * GAUSS_NODES[None, :]) - motion_start
    tau_nodes = features(*_reference(command, nodes.ravel())) @ np.asarray(command.feedforward, float)
    tau_ff = tau_nodes.reshape(nodes.shape) @ GAUSS_WEIGHTS
    n_carry = 0
    if cycle is not None:  # the carry replaces the rest before the dwell at θ_0
        n_carry = min(math.ceil(pre / dt - 1e-9), n_release)
        th_c, w_c, _ = cycle.carry.evaluate(t[:n_carry])
        th_r[:n_carry], w_r[:n_carry] = th_c, w_c
        tau_ff[:n_carry] = _step_means(cycle.carry, t[:n_carry], dt)

    arm_start = float(th_r[0]) if cycle is None or cycle.arm_start is None else float(cycle.arm_start)
    world.build(command.radius, arm_start, None if cycle is None else cycle.part_offset)
    arm_id, part_id = world.arm_id, world.part_id
    kp, kd = spec.tracking.kp, spec.tracking.kd
    fr = spec.friction
    brake = spec.release.brake_fraction
    link_slot = {PLATE: 0, OUTER: 1, INNER: 2, ARM: 3}
    # |τ| ≤ ξ(|θ̇|) = min_k (a_k + b_k |θ̇|): the pieces once, plain floats in the loop
    pieces = list(zip(*(map(float, v) for v in spec.arm.torque_curve.pieces())))
    feedforward = np.asarray(command.feedforward, float)

    # the PyBullet calls of the loop, bound once (the client wrapper costs a lookup per call)
    cid = world.client.id
    get_joint = functools.partial(pybullet.getJointState, arm_id, ARM, physicsClientId=cid)
    get_pose = functools.partial(pybullet.getBasePositionAndOrientation, part_id, physicsClientId=cid)
    get_velocity = functools.partial(pybullet.getBaseVelocity, part_id, physicsClientId=cid)
    get_contacts = functools.partial(pybullet.getContactPoints, bodyA=part_id, bodyB=arm_id, physicsClientId=cid)
    set_torque = functools.partial(pybullet.setJointMotorControl2, arm_id, ARM, pybullet.TORQUE_CONTROL, physicsClientId=cid)
    step = functools.partial(pybullet.stepSimulation, physicsClientId=cid)

    rec = _Arrays(n_total)
    theta, theta_dot, tau, tau_f = rec.theta, rec.theta_dot, rec.tau, rec.tau_f
    hold_angle = hold_gravity = None
    back: _Return | None = None
    t_stopped = math.nan
    rest = None if cycle is None else cycle.rest
    n_rest_min = n_release + (0 if rest is None else math.ceil(rest.after_release / dt - 1e-9))
    still, still_needed = 0, (0 if rest is None else max(math.ceil(rest.window / dt - 1e-9), 1))
    n_return_earliest = n_release + (0 if cycle is None else math.ceil(cycle.return_delay / dt - 1e-9))

    def read_contacts(k: int) -> None:
        # the contacts of step k, found at the pose the step started from
        contacts = get_contacts()
        if not contacts:
            return
        c, s = math.cos(theta[k]), math.sin(theta[k])
        u_com = c * rec.pos[k, 0] + s * rec.pos[k, 2]
        for cp in contacts:
            slot = link_slot.get(cp[4])
            if slot is None:
                continue
            f = cp[9]
            rec.forces[k, slot] += f
            if slot == 0:
                on_part = cp[5]
                rec.moment_plate[k] += f * (c * on_part[0] + s * on_part[2] - u_com)

    k = 0
    while True:
        if k:
            read_contacts(k - 1)
        if k >= rec.size:
            rec.grow(rec.size + math.ceil(1.0 / dt))
            theta, theta_dot, tau, tau_f = rec.theta, rec.theta_dot, rec.tau, rec.tau_f
        q, qd = get_joint()[:2]
        base_pos, base_quat = get_pose()
        lin, ang = get_velocity()
        theta[k], theta_dot[k] = q, qd
        rec.pos[k], rec.quat[k], rec.vel[k], rec.omega[k] = base_pos, base_quat, lin, ang
        speed = abs(qd)
        limit = max(min(a + b * speed for a, b in pieces), 0.0)
        if k < n_release:
            command_tau = tau_ff[k] + kp * (th_r[k] - q) + kd * (w_r[k] - qd)
        elif hold_angle is None and qd > 0.0:
            command_tau = -brake * limit
        else:
            if hold_angle is None:  # stopped: hold here against gravity
                hold_angle, t_stopped = q, k * dt
                hold_gravity = float(features(hold_angle, 0.0, 0.0)[0] @ feedforward)
            if cycle is not None and back is None and k >= n_return_earliest:
                back = _Return(cycle, hold_angle, k, dt)
            if back is not None and k < back.end:
                j = k - back.start
                command_tau = back.tau_ff[j] + kp * (back.theta[j] - q) + kd * (back.theta_dot[j] - qd)
            elif back is not None:  # back at the load pose: hold there
                command_tau = back.hold_gravity + kp * (back.hold - q) - kd * qd
            else:
                command_tau = hold_gravity + kp * (hold_angle - q) - kd * qd
        applied = min(max(command_tau, -limit), limit)
        friction = fr.viscous * qd + fr.coulomb * math.tanh(qd / fr.smoothing_speed)
        tau[k], tau_f[k] = applied, friction
        set_torque(force=applied - friction)
        step()
        if on_step is not None:
            on_step(k)
        if rest is not None:
            still = still + 1 if math.sqrt(lin[0] ** 2 + lin[1] ** 2 + lin[2] ** 2) <= rest.speed else 0
        k += 1
        returned = cycle is None or (back is not None and k >= back.end)
        if returned and (k >= n_total or (rest is not None and k >= n_rest_min and still >= still_needed)):
            break
    read_contacts(k - 1)
    rec.trim(k)
    theta, theta_dot, tau, tau_f = rec.theta, rec.theta_dot, rec.tau, rec.tau_f
    pos, quat, vel, omega, forces, moment_plate = rec.pos, rec.quat, rec.vel, rec.omega, rec.forces, rec.moment_plate
    t = np.arange(k) * dt

    R_WP = world.part_rotation_from_base(quat)
    R_AP = world.part.R_AP
    phi = np.unwrap(frames.part_angle(R_WP, R_AP))
    plane = frames.world_to_plane(pos)
    plane_v = frames.world_to_plane(vel)
    state = np.column_stack([plane, phi, plane_v, frames.spin_from_world(omega)])
    res = world.part.resting
    grasp = classify_grasp(t, theta, state, forces[:, 0], moment_plate, n_start, n_release, res.l_A, res.l_B)
    if cycle is not None and n_carry:  # the carry, from the load pose to rest at θ_0, judged on its own
        carried = classify_grasp(t, theta, state, forces[:, 0], moment_plate, 0, n_start, res.l_A, res.l_B)
        if carried.state != "held":
            grasp = dataclasses.replace(carried, detail=f"while carried to the start: {carried.detail}")
    named = {"plate": forces[:, 0], "outer": forces[:, 1], "inner": forces[:, 2], "arm": forces[:, 3]}
    sep = separation(t, theta_dot, state, named, n_release)
    tilt = np.max(frames.out_of_plane_tilt(R_WP, R_AP))
    theta_ref, theta_dot_ref = np.full(k, np.nan), np.full(k, np.nan)
    theta_ref[:n_release], theta_dot_ref[:n_release] = th_r, w_r
    if back is not None:  # the return's reference, as tracked
        j = np.arange(back.start, min(back.end, k))
        theta_ref[j], theta_dot_ref[j] = back.theta[j - back.start], back.theta_dot[j - back.start]
    release_t = n_release * dt
    phases = [("carry", 0.0, n_carry * dt), ("dwell", n_carry * dt, motion_start)] if cycle is not None else [("settle", 0.0, motion_start)]
    phases += [("throw", motion_start, release_t), ("brake", release_t, t_stopped if math.isfinite(t_stopped) else t[-1] + dt)]
    if back is not None:
        phases += [("return", back.start * dt, back.end * dt)]
    return TrialRecord(
        t=t,
        motion_start=motion_start,
        release_time=release_t,
        theta=theta,
        theta_dot=theta_dot,
        theta_ref=theta_ref,
        theta_dot_ref=theta_dot_ref,
        tau=tau,
        tau_friction=tau_f,
        position_W=pos,
        R_WP=R_WP,
        state=state,
        force_plate=forces[:, 0],
        force_outer=forces[:, 1],
        force_inner=forces[:, 2],
        force_arm=forces[:, 3],
        placement=world.placement,
        grasp=grasp,
        separation=sep,
        out_of_plane=float(np.max(np.abs(pos[:, 1]))),
        tilt=float(tilt),
        wall_time_s=time.perf_counter() - wall0,
        moment_plate=moment_plate,
        phases=tuple(phases),
        reference=None if back is None else back.motion,
    )


class _Arrays:
    """The per-step records of a trial, grown when a cycle's return runs past the planned end."""

    FIELDS = {"theta": (), "theta_dot": (), "tau": (), "tau_f": (), "pos": (3,), "quat": (4,), "vel": (3,), "omega": (3,),
              "forces": (4,), "moment_plate": ()}

    def __init__(self, n: int):
        self.size = n
        for name, shape in self.FIELDS.items():
            zeros = name in ("forces", "moment_plate")
            setattr(self, name, (np.zeros if zeros else np.empty)((n, *shape)))

    def grow(self, n: int) -> None:
        for name, shape in self.FIELDS.items():
            old = getattr(self, name)
            new = np.zeros((n, *shape))
            new[: self.size] = old
            setattr(self, name, new)
        self.size = n

    def trim(self, n: int) -> None:
        for name in self.FIELDS:
            setattr(self, name, getattr(self, name)[:n])
        self.size = n

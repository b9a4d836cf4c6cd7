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

import functools
import math
import time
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


def run_trial(world: World, command: ThrowCommand, on_step=None) -> TrialRecord:
    """Simulate one throw in ``world`` and return its ground truth.

    ``on_step(k)``, if given, is called after each step k (e.g. to watch the
    part's contacts with the rest of a cell, :mod:`cell.sim.landing`).
    """
    wall0 = time.perf_counter()
    spec = world.spec
    dt = spec.sim.time_step
    t_t = command.release_time
    n_release = math.ceil((spec.sim.settle_time + t_t) / dt - 1e-9)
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

    world.build(command.radius, float(th_r[0]))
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

    theta = np.empty(n_total)
    theta_dot = np.empty(n_total)
    tau = np.empty(n_total)
    tau_f = np.empty(n_total)
    pos = np.empty((n_total, 3))
    quat = np.empty((n_total, 4))
    vel = np.empty((n_total, 3))
    omega = np.empty((n_total, 3))
    forces = np.zeros((n_total, 4))
    moment_plate = np.zeros(n_total)
    hold_angle = hold_gravity = None

    def read_contacts(k: int) -> None:
        # the contacts of step k, found at the pose the step started from
        contacts = get_contacts()
        if not contacts:
            return
        c, s = math.cos(theta[k]), math.sin(theta[k])
        u_com = c * pos[k, 0] + s * pos[k, 2]
        for cp in contacts:
            slot = link_slot.get(cp[4])
            if slot is None:
                continue
            f = cp[9]
            forces[k, slot] += f
            if slot == 0:
                on_part = cp[5]
                moment_plate[k] += f * (c * on_part[0] + s * on_part[2] - u_com)

    for k in range(n_total):
        if k:
            read_contacts(k - 1)
        q, qd = get_joint()[:2]
        base_pos, base_quat = get_pose()
        lin, ang = get_velocity()
        theta[k], theta_dot[k] = q, qd
        pos[k], quat[k], vel[k], omega[k] = base_pos, base_quat, lin, ang
        speed = abs(qd)
        limit = max(min(a + b * speed for a, b in pieces), 0.0)
        if k < n_release:
            command_tau = tau_ff[k] + kp * (th_r[k] - q) + kd * (w_r[k] - qd)
        elif hold_angle is None and qd > 0.0:
            command_tau = -brake * limit
        else:
            if hold_angle is None:  # stopped: hold here against gravity
                hold_angle = q
                hold_gravity = float(features(hold_angle, 0.0, 0.0)[0] @ feedforward)
            command_tau = hold_gravity + kp * (hold_angle - q) - kd * qd
        applied = min(max(command_tau, -limit), limit)
        friction = fr.viscous * qd + fr.coulomb * math.tanh(qd / fr.smoothing_speed)
        tau[k], tau_f[k] = applied, friction
        set_torque(force=applied - friction)
        step()
        if on_step is not None:
            on_step(k)
    read_contacts(n_total - 1)

    R_WP = world.part_rotation_from_base(quat)
    R_AP = world.part.R_AP
    phi = np.unwrap(frames.part_angle(R_WP, R_AP))
    plane = frames.world_to_plane(pos)
    plane_v = frames.world_to_plane(vel)
    state = np.column_stack([plane, phi, plane_v, frames.spin_from_world(omega)])
    res = world.part.resting
    grasp = classify_grasp(
        t, theta, state, forces[:, 0], moment_plate, n_start, n_release, res.l_A, res.l_B
    )
    named = {"plate": forces[:, 0], "outer": forces[:, 1], "inner": forces[:, 2], "arm": forces[:, 3]}
    sep = separation(t, theta_dot, state, named, n_release)
    tilt = np.max(frames.out_of_plane_tilt(R_WP, R_AP))
    theta_ref = np.full(n_total, np.nan)
    theta_ref[:n_release] = th_r
    return TrialRecord(
        t=t,
        motion_start=motion_start,
        release_time=n_release * dt,
        theta=theta,
        theta_dot=theta_dot,
        theta_ref=theta_ref,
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
    )

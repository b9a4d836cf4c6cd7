"""Loading a part from the conveyor onto the waiting arm, in the plant.

The arm waits at rest at the conveyor's load angle, its thin plate (with the
stoppers) at the radius of the throw to come. A part at the belt's end lies
on the belt in its resting pose, its inner end B at the end's edge. A
*carrier* takes it from there: it lifts the part ``lift`` above the
stoppers' tops, carries it over the outer stopper to its place on the plate
(``inner_clearance`` from the inner stopper, off by the carrier's placement
error), lowers it to ``drop`` above the plate and lets go; the part falls
onto the plate and settles there under gravity and the plate's contacts.
Settled farther than the tolerance from its place (it came down on a
stopper, or turned), it is *misloaded*: reported with how far off, not
thrown.

Why a carrier and not the belt pushing the part on (both measured in
PyBullet, ``tools/bench_sim.py --section loading``): the plate holds the part
between two stoppers 2 mm high with 2.1 mm of play along it, so nothing can
slide it in along the plate — it has to come down from above; and in the
paper cell the belt's end lies 50 mm beyond the arm's tip with its top 4 mm
below the thin plate's: a block the belt runs off its end (0.1–1 m/s) tips
over the edge into the gap and never reaches the plate. The rubber-lined
plate (μ = 1.2) holds a part at any angle below 50°, so it would not slide
down to the inner stopper by itself either. The carrier is kinematic (its
path imposed step by step, as a servo transfer's is); the part is free from
the moment it is let go. It sets the part down touching the plate
(``drop_mm: 0``): let go 0.1 or 0.5 mm above it at the paper cell's −45°,
the impact slid it 0.26 or 0.60 mm down the plate, set down it slides 0.04 mm.

A :class:`LoadRecord` keeps the part and the arm step by step (for the
log), and where the part came to rest on the plate: the offset a cycle's
world builds it with (:class:`cell.sim.throw.Cycle`).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from cell.limits import LOADING_PRESS_S
from cell.model import frames
from cell.model.forms import features

from .grasp import relative_pose
from .world import ARM, PLATE_MARGIN, World, pybullet


# The carrier holds the part with a fixed joint of limited force: enough to carry it (CARRY_FORCE × its weight);
# at its place it presses it onto the plate (PRESS_DEPTH_M into it, at most PRESS_FORCE × its weight) for PRESS_S, so
# that the contact carries the part before it is let go. Let go touching but unloaded, the part slid 1.6-2 mm down the
# plate at -45° (the contact's first impulse popped it off); dropped from 0.5 mm, 0.6 mm.
CARRY_FORCE, PRESS_FORCE, PRESS_DEPTH_M, PRESS_S = 20.0, 2.0, 2e-4, LOADING_PRESS_S
EDGE_GAP_M = 1e-3  # a part waiting at the belt's end stops this short of its edge


@dataclass(frozen=True)
class BeltEnd:
    """The belt's discharge end in the throwing plane: its edge at (x, y) [m]; ``angle`` [rad]: the direction the
    belt runs away from the arm (its top surface's direction; the top's normal is that turned by +90°)."""

    x: float
    y: float
    angle: float


@dataclass(frozen=True, eq=False)
class LoadRecord:
    """A loading, step by step, and where the part came to rest.

    Attributes
    ----------
    t : (n,) s on the loading's clock (0: the carrier takes the part at the belt's end).
    theta, theta_dot, tau : (n,) the arm holding the load pose.
    position_W : (n, 3) m, R_WP : (n, 3, 3) — the part.
    let_go : s — when the carrier let the part go.
    offset : (3,) (Δu [m], Δv [m], Δangle [rad]) of the settled part from its place on the plate, in the arm frame.
    misloaded : it settled out of pose (beyond the tolerance); ``detail`` says how far off.
    wall_time_s : s of computation.
    """

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    tau: np.ndarray
    position_W: np.ndarray
    R_WP: np.ndarray
    let_go: float
    offset: np.ndarray
    misloaded: bool
    detail: str
    wall_time_s: float

    @property
    def duration(self) -> float:
        return float(self.t[-1] + (self.t[1] - self.t[0] if self.t.size > 1 else 0.0))

    @property
    def distance(self) -> float:
        """How far [m] the part settled from its place on the plate (in the plane)."""
        return float(np.hypot(self.offset[0], self.offset[1]))


def belt_pose(belt: BeltEnd, res) -> tuple[np.ndarray, float]:
    """(CoM (2,) in the plane, u-axis angle [rad]) of a part (its :class:`~cell.model.RestingGeometry` ``res``)
    waiting at the belt's end: resting on the belt's top, its inner end B ``EDGE_GAP_M`` from the edge."""
    edge_gap = EDGE_GAP_M
    c, s = math.cos(belt.angle), math.sin(belt.angle)
    along, up = res.l_B + edge_gap, res.height
    return np.array([belt.x + c * along - s * up, belt.y + s * along + c * up]), belt.angle


def carrier_path(world: World, belt: BeltEnd, load_angle: float, radius: float, error: float) -> list[tuple[np.ndarray, float]]:
    """The carrier's waypoints (CoM (2,) in the plane, the part's u-axis angle): at the belt's end; lifted off it;
    beyond the arm's tip, as high as it crosses the plate (its resting face ``lift`` above the stoppers' tops);
    over its place; let go (``drop`` above the plate)."""
    spec, lo = world.spec, world.spec.loading
    res = world.part.resting
    h, hs = spec.arm.thrower_plate_thickness, spec.arm.stopper_height
    d = h + res.height  # the CoM above the arm's top surface when the part rests on the plate
    rest_u = radius + error
    high = d + hs + lo.lift  # the CoM's height above the arm's top while it crosses the plate
    at = world.placement
    tip = max(spec.arm.plate_length / 2 - spec.arm.pivot_offset, at.outer_face + spec.stoppers.thickness + PLATE_MARGIN)
    c0, a0 = belt_pose(belt, res)
    up = np.array([-math.sin(a0), math.cos(a0)])
    c1 = c0 + up * (h + hs + lo.lift)  # lifted off the belt
    c2 = frames.arm_to_plane(load_angle, np.array([tip + res.l_B + EDGE_GAP_M, high]))  # beyond the tip, up high
    c3 = frames.arm_to_plane(load_angle, np.array([rest_u, high]))  # over its place, above the stoppers
    c4 = frames.arm_to_plane(load_angle, np.array([rest_u, d + lo.drop]))  # where it is let go
    return [(c0, a0), (c1, a0), (c2, load_angle), (c3, load_angle), (c4, load_angle)]


def load_part(world: World, belt: BeltEnd, load_angle: float, radius: float, hold_feedforward, rng=None,
              theta_start: float | None = None) -> LoadRecord:
    """Load the world's part from the belt's end onto the arm held at ``load_angle`` [rad], the plate at ``radius`` [m].

    ``hold_feedforward`` (7,): the nominal torque's form for holding the arm (with its part); ``rng`` draws the
    carrier's random placement error (None: none); ``theta_start``: where the arm is when the loading starts
    (None: at the load angle; the cycle before may leave it a little short, and the hold pulls it in while the
    carrier travels). The world is built afresh.
    """
    wall0 = time.perf_counter()
    spec, lo = world.spec, world.spec.loading
    dt = spec.sim.time_step
    error = lo.placement_error + (float(rng.normal(0.0, lo.placement_noise)) if rng is not None and lo.placement_noise > 0 else 0.0)
    world.build(radius, load_angle if theta_start is None else float(theta_start))
    path = carrier_path(world, belt, load_angle, radius, error)
    pos_xy = np.array([p for p, _ in path])
    angles = np.array([a for _, a in path])
    lengths = np.linalg.norm(np.diff(pos_xy, axis=0), axis=1)
    s_nodes = np.concatenate([[0.0], np.cumsum(lengths)])
    travel = float(s_nodes[-1] / lo.speed)
    n_carry = max(math.ceil(travel / dt - 1e-9), 1)

    cid = world.client.id
    arm_id, part_id = world.arm_id, world.part_id
    get_joint = functools.partial(pybullet.getJointState, arm_id, ARM, physicsClientId=cid)
    get_pose = functools.partial(pybullet.getBasePositionAndOrientation, part_id, physicsClientId=cid)
    set_torque = functools.partial(pybullet.setJointMotorControl2, arm_id, ARM, pybullet.TORQUE_CONTROL, physicsClientId=cid)
    kp, kd, fr = spec.tracking.kp, spec.tracking.kd, spec.friction
    hold = float(features(load_angle, 0.0, 0.0)[0] @ np.asarray(hold_feedforward, float))
    pieces = list(zip(*(map(float, v) for v in spec.arm.torque_curve.pieces())))
    R_AP = world.part.R_AP
    weight = world.mass * spec.gravity
    n_press = math.ceil(PRESS_S / dt - 1e-9)
    press_dir = -np.array([-math.sin(load_angle), math.cos(load_angle)])  # into the plate

    def target(k: int) -> tuple[np.ndarray, float]:
        """The carrier's pose at step k: along its path, then pressing the part onto the plate."""
        if k < n_carry:
            s = min(k * dt * lo.speed, s_nodes[-1])
            j = int(np.clip(np.searchsorted(s_nodes, s, side="right") - 1, 0, len(lengths) - 1))
            f = (s - s_nodes[j]) / lengths[j] if lengths[j] > 0 else 1.0
            return pos_xy[j] + f * (pos_xy[j + 1] - pos_xy[j]), float(angles[j] + f * (angles[j + 1] - angles[j]))
        depth = PRESS_DEPTH_M * min((k - n_carry + 1) / (n_press / 2), 1.0)
        return pos_xy[-1] + press_dir * depth, float(angles[-1])

    # the part at the belt's end, held by the carrier: a fixed joint to the world whose force is limited
    p0, a0 = target(0)
    q0 = frames.quaternion_from_matrix(world.base_rotation(frames.part_rotation(a0, R_AP)))
    pybullet.resetBasePositionAndOrientation(part_id, list(frames.plane_to_world(p0)), list(q0), physicsClientId=cid)
    grip = pybullet.createConstraint(part_id, -1, -1, -1, pybullet.JOINT_FIXED, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0],
                                     list(frames.plane_to_world(p0)), childFrameOrientation=list(q0), physicsClientId=cid)
    n_let_go = n_carry + n_press
    n_total = n_let_go + math.ceil(lo.settle / dt - 1e-9)
    theta, theta_dot, tau = np.empty(n_total), np.empty(n_total), np.empty(n_total)
    pos, quat = np.empty((n_total, 3)), np.empty((n_total, 4))
    for k in range(n_total):
        if k < n_let_go:
            p, a = target(k)
            q_W = frames.quaternion_from_matrix(world.base_rotation(frames.part_rotation(a, R_AP)))
            force = CARRY_FORCE * weight if k < n_carry else PRESS_FORCE * weight
            pybullet.changeConstraint(grip, list(frames.plane_to_world(p)), jointChildFrameOrientation=list(q_W),
                                      maxForce=force, physicsClientId=cid)
        elif k == n_let_go:
            pybullet.removeConstraint(grip, physicsClientId=cid)
        q, qd = get_joint()[:2]
        base_pos, base_quat = get_pose()
        theta[k], theta_dot[k] = q, qd
        pos[k], quat[k] = base_pos, base_quat
        limit = max(min(a_ + b_ * abs(qd) for a_, b_ in pieces), 0.0)
        command = min(max(hold + kp * (load_angle - q) - kd * qd, -limit), limit)
        tau[k] = command
        set_torque(force=command - (fr.viscous * qd + fr.coulomb * math.tanh(qd / fr.smoothing_speed)))
        pybullet.stepSimulation(physicsClientId=cid)
    R_WP = world.part_rotation_from_base(quat)
    state = np.column_stack([frames.world_to_plane(pos), frames.part_angle(R_WP, R_AP)])
    rel = relative_pose(theta[-1:], state[-1:])[0]  # (u, v, angle − θ) of the settled part
    nominal = np.array([world.placement.radius, world.placement.height, 0.0])
    offset = rel - nominal
    offset[2] = (offset[2] + math.pi) % (2 * math.pi) - math.pi
    far, turned = float(np.hypot(offset[0], offset[1])), abs(float(offset[2]))
    misloaded = far > lo.tolerance or turned > lo.angle_tolerance
    detail = (f"settled {far * 1e3:.2f} mm from its place on the plate ({offset[0] * 1e3:+.2f} mm along the arm, "
              f"{offset[1] * 1e3:+.2f} mm off it) and turned {math.degrees(turned):.2f}° (tolerance "
              f"{lo.tolerance * 1e3:.2f} mm, {math.degrees(lo.angle_tolerance):.2f}°)")
    return LoadRecord(np.arange(n_total) * dt, theta, theta_dot, tau, pos, R_WP, n_let_go * dt, offset, misloaded, detail,
                      time.perf_counter() - wall0)

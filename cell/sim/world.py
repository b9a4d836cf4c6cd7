"""The PyBullet world of one trial: the arm at one throwing radius, and the part resting on it.

One :class:`World` owns one PyBullet client in DIRECT mode (no GUI, no shared
global state), so plants in one process never interfere. Every trial resets
the simulation and builds the arm again, because sliding the thin plate to a
new throwing radius moves links of the arm.

The arm is one multibody (world frame = the paper's plane as x–z, see
:mod:`cell.model.frames`; the link frames at θ = 0 have u along world x and v
along world z):

==========  ===========================================  ===================
link        shape (arm frame)                            joint
==========  ===========================================  ===================
0 arm       main plate; top surface through the pivot    revolute about −y
1 plate     thin plate under the part                    fixed to link 0
2 outer     stopper beyond the part's outer end A        fixed to link 0
3 inner     stopper before the part's inner end B        fixed to link 0
==========  ===========================================  ===================

The stoppers are links of their own so they can be frictionless while the
thin plate is not (PyBullet keeps one friction per link). Settings, each
verified by ``tests/test_sim_world.py`` or measured with ``tools/bench_sim.py``:

- time step 0.5 ms or finer (at 1/240 s the paper's throw slips on the plate
  and misses by 80°, a part bearing on a stopper sinks 0.2 mm into it, and
  thin walls tunnel at 3 m/s; CCD does not help); the controller runs at it;
- linear and angular damping 0 (PyBullet's default 0.04 costs the paper's
  0.25 s flight 6 mm and 0.9 rad/s of spin, 12° at the goal), joint damping 0;
- the default velocity motor switched off before torque control;
- friction and restitution multiply between two bodies, and contact
  stiffnesses add in series: the part carries 1, 1 and (when compliance is
  set) a rigid 1e12 N/m with no damping, so every arm link carries the pair's
  values;
- mass and inertia of every body set explicitly (PyBullet takes a compound's
  inertia from its bounding box), with the part's base frame at its CoM;
- the part is put 0.1 mm from the inner stopper (touching both stoppers
  exactly spins it up spuriously); the outer stopper stands 2 mm beyond it, so
  a part that the rubber-lined plate holds leaves without touching it (a part
  bearing on it at release is pushed while it rises past the 2 mm edge, and
  loses 2–6 rad/s of spin: ``tools/bench_sim.py --section push``);
- one physics server per World, connected directly (pybullet_utils'
  BulletClient prints to stdout, which ``cell throw --json`` owns).
"""

from __future__ import annotations

import functools
import os

import numpy as np

from cell.model import frames

from .part import collision_pieces
from .record import PartOnArm
from .spec import PartBody, PlantSpec


def _import_pybullet():
    """Import pybullet without its build-time banner on stderr (``cell throw`` keeps its streams clean)."""
    try:
        saved = os.dup(2)
    except OSError:  # no real stderr (embedded interpreter): import as is
        import pybullet

        return pybullet
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet


pybullet = _import_pybullet()


class Client:
    """One PyBullet physics server in DIRECT mode; ``client.f(...)`` calls ``pybullet.f(..., physicsClientId=id)``.

    (pybullet_utils' BulletClient prints ``argv[0]=`` to stdout when it connects,
    which would corrupt ``cell throw --json``.)
    """

    def __init__(self) -> None:
        self.id = pybullet.connect(pybullet.DIRECT)

    def __getattr__(self, name: str):
        return functools.partial(getattr(pybullet, name), physicsClientId=self.id)

    def disconnect(self) -> None:
        pybullet.disconnect(physicsClientId=self.id)


ARM, PLATE, OUTER, INNER = 0, 1, 2, 3
LINK_NAMES = {ARM: "arm", PLATE: "plate", OUTER: "outer_stopper", INNER: "inner_stopper"}
FIXTURE_MASS = 1e-4  # kg: thin plate and stoppers are massless in the nominal model
PART_RIGID_STIFFNESS = 1e12  # N/m: the part's own stiffness, in series with the arm link's
PLATE_MARGIN = 0.005  # m: the thin plate extends this far beyond the stoppers


class World:
    """One PyBullet client holding the arm and the part.

    Parameters
    ----------
    spec : the plant.
    part : the part (its true mass properties follow from ``spec.part_error``).
    """

    def __init__(self, spec: PlantSpec, part: PartBody):
        self.spec = spec
        self.part = part
        self.kind, self.pieces = collision_pieces(part)
        self.mass = part.mass * spec.part_error.mass_factor
        inertia = np.asarray(part.inertia, float) * spec.part_error.inertia_factor
        off = inertia - np.diag(np.diag(inertia))
        if np.max(np.abs(off)) <= 1e-9 * np.max(np.abs(inertia)):
            self.R_PI = np.eye(3)  # the part's axes are principal
            self.inertia_diagonal = np.diag(inertia).copy()
        else:
            eigvals, eigvecs = np.linalg.eigh(inertia)
            if np.linalg.det(eigvecs) < 0:
                eigvecs[:, 0] *= -1
            self.R_PI = eigvecs  # inertial frame I in P
            self.inertia_diagonal = eigvals
        self.client = Client()
        self.arm_id = -1
        self.part_id = -1
        self.placement: PartOnArm | None = None

    # ------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        if getattr(self, "client", None) is not None:  # None, or never made (a signal inside __init__)
            try:
                self.client.disconnect()
            except pybullet.error:
                pass
            self.client = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # a World that is dropped still frees its client
        self.close()

    # ------------------------------------------------------------------ building
    def build(self, radius: float, theta0: float) -> PartOnArm:
        """Reset the simulation; the arm at θ = ``theta0`` [rad] at rest, the part on it at ``radius`` [m]."""
        p, spec = self.client, self.spec
        p.resetSimulation()
        p.setGravity(0.0, 0.0, -spec.gravity)
        p.setPhysicsEngineParameter(
            fixedTimeStep=spec.sim.time_step,
            numSubSteps=0,
            numSolverIterations=spec.sim.solver_iterations,
            deterministicOverlappingPairs=1,
        )
        res = self.part.resting
        arm = spec.arm
        d = arm.thrower_plate_thickness + res.height
        st = spec.stoppers
        placement = PartOnArm(radius, d, radius + res.l_A + st.outer_clearance, radius - res.l_B - st.inner_clearance)
        self.arm_id = self._build_arm(placement)
        p.resetJointState(self.arm_id, ARM, theta0, 0.0)
        p.setJointMotorControl2(self.arm_id, ARM, pybullet.VELOCITY_CONTROL, force=0.0)
        self.part_id = self._build_part(placement, theta0)
        self.placement = placement
        return placement

    def _build_arm(self, at: PartOnArm) -> int:
        p, spec, arm, contact = self.client, self.spec, self.spec.arm, self.spec.contact
        L, W, t = arm.plate_length, arm.plate_width, arm.plate_thickness
        h, hs, s = arm.thrower_plate_thickness, arm.stopper_height, self.spec.stoppers.thickness
        plate_lo, plate_hi = at.inner_face - s - PLATE_MARGIN, at.outer_face + s + PLATE_MARGIN
        com_arm = [-arm.pivot_offset, 0.0, -t / 2]
        # (half extents, link position in the arm link's frame) of each link's box
        boxes = [
            ([L / 2, W / 2, t / 2], [0.0, 0.0, 0.0]),
            ([(plate_hi - plate_lo) / 2, W / 2, max(h, 1e-4) / 2], [(plate_hi + plate_lo) / 2, 0.0, h / 2 if h > 0 else -5e-5]),
            ([s / 2, W / 2, hs / 2], [at.outer_face + s / 2, 0.0, h + hs / 2]),
            ([s / 2, W / 2, hs / 2], [at.inner_face - s / 2, 0.0, h + hs / 2]),
        ]
        shapes = [p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=boxes[0][0], collisionFramePosition=com_arm)]
        shapes += [p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half) for half, _ in boxes[1:]]
        body = p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=-1,
            basePosition=[0.0, 0.0, 0.0],
            linkMasses=[arm.plate_mass] + [FIXTURE_MASS] * 3,
            linkCollisionShapeIndices=shapes,
            linkVisualShapeIndices=[-1] * 4,
            linkPositions=[pos for _, pos in boxes],
            linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * 4,
            linkInertialFramePositions=[com_arm] + [[0.0, 0.0, 0.0]] * 3,
            linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * 4,
            linkParentIndices=[0, 1, 1, 1],  # 0 is the base, k is link k − 1
            linkJointTypes=[pybullet.JOINT_REVOLUTE] + [pybullet.JOINT_FIXED] * 3,
            linkJointAxis=[list(frames.PLANE_NORMAL_W)] + [[0.0, 0.0, 1.0]] * 3,
        )
        p.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0)
        m = arm.plate_mass
        I_yy = m * (L**2 + t**2) / 12 + arm.extra_inertia  # the rotor adds inertia, not mass
        diag = [[m * (W**2 + t**2) / 12, I_yy, m * (L**2 + W**2) / 12]]
        for half, _ in boxes[1:]:
            a, b, c = (2 * x for x in half)
            diag.append([FIXTURE_MASS * (b * b + c * c) / 12, FIXTURE_MASS * (a * a + c * c) / 12, FIXTURE_MASS * (a * a + b * b) / 12])
        friction = [contact.plate_friction, contact.plate_friction, contact.stopper_friction, contact.stopper_friction]
        for link in (ARM, PLATE, OUTER, INNER):
            kwargs = dict(
                localInertiaDiagonal=diag[link],
                lateralFriction=friction[link],
                spinningFriction=0.0,
                rollingFriction=0.0,
                restitution=contact.restitution,
                jointDamping=0.0,
            )
            if contact.stiffness is not None:
                kwargs.update(contactStiffness=contact.stiffness, contactDamping=contact.damping)
            p.changeDynamics(body, link, **kwargs)
        return body

    def _build_part(self, at: PartOnArm, theta0: float) -> int:
        p, part = self.client, self.part
        if self.kind == "boxes":
            halves = [list(b.half_extents) for b in self.pieces]
            centers = [list(b.center - part.com) for b in self.pieces]
            if len(halves) == 1:
                shape = p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=halves[0], collisionFramePosition=centers[0])
            else:
                shape = p.createCollisionShapeArray(
                    [pybullet.GEOM_BOX] * len(halves), halfExtents=halves, collisionFramePositions=centers
                )
        else:
            shape = p.createCollisionShape(pybullet.GEOM_MESH, vertices=(self.pieces[0] - part.com).tolist())
        p_W, q_W = self.part_pose_world(theta0, at)
        body = p.createMultiBody(
            baseMass=self.mass,
            baseCollisionShapeIndex=shape,
            baseVisualShapeIndex=-1,
            basePosition=list(p_W),
            baseOrientation=list(q_W),
            baseInertialFramePosition=[0.0, 0.0, 0.0],
            baseInertialFrameOrientation=list(frames.quaternion_from_matrix(self.R_PI)),
        )
        kwargs = dict(
            mass=self.mass,
            localInertiaDiagonal=list(self.inertia_diagonal),
            lateralFriction=1.0,
            spinningFriction=0.0,
            rollingFriction=0.0,
            restitution=1.0,
            linearDamping=0.0,
            angularDamping=0.0,
        )
        if self.spec.contact.stiffness is not None:
            kwargs.update(contactStiffness=PART_RIGID_STIFFNESS, contactDamping=0.0)
        p.changeDynamics(body, -1, **kwargs)
        return body

    def part_pose_world(self, theta: float, at: PartOnArm) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and quaternion (4,) of the part's base frame (its CoM, P axes) resting at ``at``."""
        c_plane = frames.arm_to_plane(theta, np.array([at.radius, at.height]))
        return frames.plane_to_world(c_plane), frames.quaternion_from_matrix(frames.part_rotation(theta, self.part.R_AP))

    def part_rotation_from_base(self, q_base) -> np.ndarray:
        """R_WP (..., 3, 3) from the quaternion(s) (..., 4) PyBullet reports for the part (its inertial frame's)."""
        return frames.matrix_from_quaternion(q_base) @ self.R_PI.T

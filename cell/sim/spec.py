"""What the plant is made of, in SI: the arm as built, the part as it really is, and the mismatch.

These values are the plant's truth. The nominal model (:mod:`cell.model`) and
the planners never read them: the gap between the two is what the learner
closes. :func:`cell.task.files.load.plant_spec` and :func:`cell.task.files.load.part_body`
build them from the layout's ``plant:`` section and the part file (where every
field is documented with its default and the reason for it); tests build
variants with :func:`dataclasses.replace`.

No pybullet here: the task layer imports this module to convert files.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from cell.model import RestingGeometry, TorqueSpeedCurve


@dataclass(frozen=True)
class ArmBody:
    """The arm as the plant builds it.

    Attributes
    ----------
    plate_length, plate_width, plate_thickness : m — the main plate (a homogeneous box
        whose top surface passes through the pivot).
    plate_mass : kg.
    pivot_offset : m — pivot position along the plate from its centre, outward positive.
    extra_inertia : kg m² — rotor and gear inertia reflected to the joint.
    theta_min, theta_max : rad — joint limits (reported, not enforced by the plant).
    theta_dot_max : rad/s.
    torque_curve : the actuator's torque–speed curve ξ; |τ| ≤ ξ(|θ̇|) in every quadrant.
    thrower_plate_thickness : m — the thin plate under the part.
    stopper_height : m — above the thin plate.
    """

    plate_length: float
    plate_width: float
    plate_thickness: float
    plate_mass: float
    pivot_offset: float
    extra_inertia: float
    theta_min: float
    theta_max: float
    theta_dot_max: float
    torque_curve: TorqueSpeedCurve
    thrower_plate_thickness: float
    stopper_height: float

    @property
    def inertia(self) -> float:
        """Inertia about the pivot [kg m²]: the plate about its CoM, the parallel axis term and the rotor."""
        L, t, m = self.plate_length, self.plate_thickness, self.plate_mass
        return m * (L**2 + t**2) / 12 + m * (self.pivot_offset**2 + (t / 2) ** 2) + self.extra_inertia


@dataclass(frozen=True)
class Tracking:
    """The joint's PD compensator (plus the nominal feed-forward): τ = τ_ff + kp e + kd ė."""

    kp: float  # N m/rad
    kd: float  # N m s/rad


@dataclass(frozen=True)
class JointFriction:
    """The joint's true friction: τ_f = viscous θ̇ + coulomb tanh(θ̇ / smoothing_speed)."""

    viscous: float  # N m s/rad
    coulomb: float  # N m
    smoothing_speed: float  # rad/s: below this the Coulomb term fades linearly through zero


@dataclass(frozen=True)
class PartError:
    """The part's true mass properties as factors on the homogeneous values the model uses."""

    mass_factor: float
    inertia_factor: float


@dataclass(frozen=True)
class Contact:
    """Part–arm contact. Friction and restitution are the values of the pair.

    ``stiffness`` None means PyBullet's rigid contact (position correction only).
    """

    plate_friction: float
    stopper_friction: float
    restitution: float
    stiffness: float | None  # N/m per contact point
    damping: float  # N s/m per contact point


@dataclass(frozen=True)
class Stoppers:
    """The stoppers as built: the gap to the part at each end, and their ``thickness`` along the arm.

    The part is put on the thin plate ``inner_clearance`` from the inner
    stopper; the outer stopper is ``outer_clearance`` beyond its outer end.
    """

    inner_clearance: float  # m
    outer_clearance: float  # m
    thickness: float  # m


@dataclass(frozen=True)
class ReleaseSpec:
    """The release: from t_t the arm brakes at ``brake_fraction`` of its torque limit until it stops."""

    brake_fraction: float


@dataclass(frozen=True)
class CameraSpec:
    """The flight camera: marker positions in the throwing plane.

    Frames are taken at ``rate_hz`` on the plant clock from ``window_start`` after
    the commanded release until ``window_end`` (None: the planned flight time),
    with Gaussian noise ``noise`` [m] on each marker coordinate and each frame lost
    with probability ``drop_probability``. Each marker seen is, with probability
    ``outlier_probability``, a gross error instead (a reflection or a marker
    mistaken for another): displaced by ``outlier`` [m] in a random direction.
    """

    rate_hz: float
    noise: float  # m
    drop_probability: float
    window_start: float  # s after release
    window_end: float | None  # s after release
    outlier_probability: float = 0.0
    outlier: float = 0.02  # m


@dataclass(frozen=True)
class LoadingSpec:
    """The carrier that takes a part from the belt's end onto the waiting arm (:mod:`cell.sim.loading`).

    It lifts the part ``lift`` above the stoppers' tops, carries it at ``speed`` over
    the outer stopper, lowers it to ``drop`` above the thin plate at its place by the
    inner stopper (off by ``placement_error`` plus a seeded draw of σ ``placement_noise``
    along the arm) and lets go; the part settles for ``settle``. Farther than
    ``tolerance`` [m] or ``angle_tolerance`` [rad] from its place, it is misloaded.
    """

    speed: float = 0.5  # m/s
    lift: float = 0.003  # m
    drop: float = 0.0  # m
    settle: float = 0.1  # s
    placement_error: float = 0.0  # m
    placement_noise: float = 0.0  # m
    tolerance: float = 5e-4  # m
    angle_tolerance: float = float(np.radians(0.5))  # rad


@dataclass(frozen=True)
class SimSettings:
    """Integrator settings (see :mod:`cell.sim.world` for why these values)."""

    time_step: float  # s
    solver_iterations: int
    settle_time: float  # s the part rests on the held arm before the motion starts


@dataclass(frozen=True)
class PlantSpec:
    """Everything the plant is, apart from the part: arm, gravity, integrator, mismatch and camera."""

    arm: ArmBody
    gravity: float  # m/s²
    sim: SimSettings
    tracking: Tracking
    friction: JointFriction
    part_error: PartError
    contact: Contact
    stoppers: Stoppers
    release: ReleaseSpec
    camera: CameraSpec
    loading: LoadingSpec = LoadingSpec()

    def mismatch(self) -> dict:
        """The mismatch in force, JSON-ready (SI units, keys say so)."""
        c = self.contact
        return {
            "time_step_s": self.sim.time_step,
            "tracking": {"kp_Nm_per_rad": self.tracking.kp, "kd_Nms_per_rad": self.tracking.kd},
            "joint_friction": {"viscous_Nms": self.friction.viscous, "coulomb_Nm": self.friction.coulomb},
            "part_error": asdict(self.part_error),
            "contact": {
                "plate_friction": c.plate_friction,
                "stopper_friction": c.stopper_friction,
                "restitution": c.restitution,
                "stiffness_N_per_m": c.stiffness,
                "damping_Ns_per_m": c.damping,
            },
            "stoppers": {
                "height_m": self.arm.stopper_height,
                "inner_clearance_m": self.stoppers.inner_clearance,
                "outer_clearance_m": self.stoppers.outer_clearance,
                "thickness_m": self.stoppers.thickness,
            },
            "release": {"brake_fraction": self.release.brake_fraction},
            "camera": {
                "rate_hz": self.camera.rate_hz,
                "noise_m": self.camera.noise,
                "drop_probability": self.camera.drop_probability,
                "window_start_s": self.camera.window_start,
                "window_end_s": self.camera.window_end,
                "outlier_probability": self.camera.outlier_probability,
                "outlier_m": self.camera.outlier,
            },
        }


@dataclass(frozen=True, eq=False)
class PartBody:
    """The part as the plant has it (before :class:`PartError` is applied).

    Attributes
    ----------
    name, pose : the part and its resting pose.
    vertices : (n, 3) float, m — the mesh in the part frame P.
    faces : (f, 3) int.
    mass : kg — the nominal (homogeneous) mass.
    com : (3,) float, m — the centre of mass in P.
    inertia : (3, 3) float, kg m² — about the CoM, in P axes.
    R_AP : (3, 3) float — P's axes in the arm frame (u, v, w) in this pose.
    resting : the resting geometry (l_A, l_B, CoM height) the stoppers are placed by.
    markers : (k, 3) float, m, in P, or None for the default (the hull corners on the
        face that looks at the camera).
    marker_names : names of the markers (empty for the default).
    pieces : the part's convex pieces, each (n_i, 3) float, m, in P — the compiler's own
        (:attr:`cell.task.files.specs.PartSpec.pieces`); None: decomposed from the mesh here.
    pieces_are_boxes : every piece is an axis-aligned box (built as PyBullet boxes).
    """

    name: str
    pose: str
    vertices: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    R_AP: np.ndarray
    resting: RestingGeometry
    markers: np.ndarray | None = None
    marker_names: tuple[str, ...] = ()
    pieces: tuple[np.ndarray, ...] | None = field(default=None, repr=False)
    pieces_are_boxes: bool = False

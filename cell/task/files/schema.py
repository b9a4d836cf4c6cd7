"""Pydantic models of the files a user writes: parts and layouts.

These models describe the FILES, not the physics: keys carry their units as
the user writes them (``length_mm``, ``theta_max_deg``), and the conversion
to SI happens once, in :mod:`cell.task.files.load`. They are the one source of
truth for validation and for the JSON Schema that ``cell schema`` exports
(see :data:`SCHEMAS`), so every field has a description.

Models are frozen and hold tuples, not lists. Cross-field checks raise
:class:`FieldError` (or several at once, :class:`FieldErrors`), which names
the offending field relative to the model that raised it; the loader uses
that path to point the message at the right ``file:line:col``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, Strict, field_validator, model_validator

from cell.limits import MAX_NUMBER, MIN_NUMBER

# --------------------------------------------------------------------------- basics


class FieldError(ValueError):
    """A validation failure that names the field it is about.

    Parameters
    ----------
    path : tuple of str and int — field path relative to the model (or field)
        whose validator raises it; ``()`` for the model itself.
    message : str — short, lower-case, e.g. ``"must be > theta_min_deg (-90)"``.
    """

    def __init__(self, path: tuple[str | int, ...], message: str) -> None:
        super().__init__(message)
        self.path = tuple(path)
        self.message = message


class FieldErrors(ValueError):
    """Several :class:`FieldError` found by one validator, reported together."""

    def __init__(self, errors: list[FieldError]) -> None:
        super().__init__("; ".join(e.message for e in errors))
        self.errors = list(errors)


def _raise_all(errors: list[FieldError]) -> None:
    if len(errors) == 1:
        raise errors[0]
    if errors:
        raise FieldErrors(errors)


class _File(BaseModel):
    """Base of every file model: immutable, unknown keys rejected, finite numbers."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


def _in_range(x: float) -> float:
    """Every number of a file: 0, or between MIN_NUMBER and MAX_NUMBER in magnitude (see cell.limits)."""
    if x != 0 and not MIN_NUMBER <= abs(x) <= MAX_NUMBER:
        raise ValueError(f"out of range: numbers in cell files are 0 or between {_e(MIN_NUMBER)} and {_e(MAX_NUMBER)} "
                         f"in magnitude (got {_e(x)})")
    return x


def _e(x: float) -> str:
    """``1e9``, ``1e-12``, ``2.5e300``: a number far from 1 as it is written."""
    return f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


# Strict scalars: YAML already typed them, so "18" or `yes` is not a number.
Number = Annotated[float, Strict(), AfterValidator(_in_range)]
Positive = Annotated[float, Strict(), Field(gt=0), AfterValidator(_in_range)]
Text = Annotated[str, Strict()]
Name = Annotated[str, Strict(), Field(pattern=r"^[A-Za-z0-9_.\-]+$", min_length=1)]
Axis = Literal["+x", "-x", "+y", "-y", "+z", "-z"]

_AXES: tuple[str, ...] = ("+x", "-x", "+y", "-y", "+z", "-z")


def _exactly_one(model: BaseModel, names: tuple[str, ...]) -> FieldError | None:
    """The FieldError if not exactly one of the optional fields ``names`` is set, else None."""
    given = [n for n in names if getattr(model, n) is not None]
    if len(given) == 1:
        return None
    if not given:
        if len(names) == 1:
            return FieldError((names[0],), "required key missing")
        return FieldError((), f"one of {' / '.join(names)} is required")
    return FieldError((given[1],), f"give only one of {' / '.join(names)} (also got {given[0]})")


def format_number(x: float) -> str:
    """A number as the user would write it: ``90``, not ``90.0`` (strict floats turn ints into floats)."""
    x = float(x)
    return str(int(x)) if x.is_integer() and abs(x) < 1e15 else repr(x)


_num = format_number


# --------------------------------------------------------------------------- part files


class MeshRef(_File):
    """A mesh file of the part, in the part frame P."""

    file: Text = Field(
        min_length=1,
        description="Mesh file (OBJ, STL, PLY, ...), relative to the part file's folder; "
        "it must lie in that folder or below it.",
    )
    units: Literal["m", "mm"] = Field(description="Length unit of the mesh's vertices: m or mm. Never guessed.")


from .schema_shapes import HShape, TShape  # noqa: E402 (they build on the basics above)


class Shape(_File):
    """A generated shape in the part frame P, centred on its bounding box (for box and H also its CoM)."""

    box_mm: tuple[Positive, Positive, Positive] | None = Field(
        default=None,
        description="Box edge lengths along the part's x, y, z axes [mm].",
    )
    h: HShape | None = Field(default=None, description="The letter H in the part's x–z plane, extruded along y.")
    t: TShape | None = Field(default=None, description="The letter T in the part's x–z plane (bar on top, +z), extruded along y.")

    @model_validator(mode="after")
    def _one_kind(self) -> Shape:
        _raise_all([e for e in [_exactly_one(self, ("box_mm", "h", "t"))] if e])
        return self


class RestingPose(_File):
    """One face the part can rest on, named by the part axes that point down and outward."""

    name: Name = Field(description="Name of the pose, used by jobs (e.g. flat, on_end).")
    down: Axis = Field(description="Part axis that points down onto the arm: one of +x -x +y -y +z -z.")
    outward: Axis = Field(
        description="Part axis that points along the arm, away from the pivot; perpendicular to down."
    )

    @model_validator(mode="after")
    def _perpendicular(self) -> RestingPose:
        if self.down[1] == self.outward[1]:
            allowed = ", ".join(a for a in _AXES if a[1] != self.down[1])
            raise FieldError(("outward",), f"must be perpendicular to down ({self.down}): one of {allowed}")
        return self


class Marker(_File):
    """A marker on the part, seen by the flight camera."""

    name: Name = Field(description="Name of the marker.")
    position_mm: tuple[Number, Number, Number] = Field(description="Position in the part frame P [mm].")


class PartFile(_File):
    """A part file (``parts/*.yaml``): one rigid, homogeneous part and its resting poses."""

    name: Name = Field(description="Name of the part, used by jobs and pallets.")
    mass_kg: Number | None = Field(default=None, gt=0, description="Total mass [kg] (or give density_kgpm3).")
    density_kgpm3: Number | None = Field(
        default=None, gt=0, description="Homogeneous density [kg/m³]; the mass follows from the volume."
    )
    mesh: MeshRef | None = Field(default=None, description="The part's mesh (or give shape).")
    shape: Shape | None = Field(default=None, description="A generated shape (or give mesh).")
    resting_poses: tuple[RestingPose, ...] = Field(
        min_length=1, description="Faces the part can rest on; the first is the default."
    )
    markers: tuple[Marker, ...] | None = Field(
        default=None,
        min_length=2,
        description="Markers the flight camera tracks (at least two); default: the corners of the face toward the camera.",
    )

    @field_validator("markers")
    @classmethod
    def _unique_markers(cls, markers: tuple[Marker, ...] | None) -> tuple[Marker, ...] | None:
        seen: dict[str, int] = {}
        for i, marker in enumerate(markers or ()):
            if marker.name in seen:
                raise FieldError((i, "name"), f"duplicate marker name {marker.name!r} (also markers[{seen[marker.name]}])")
            seen[marker.name] = i
        return markers

    @field_validator("resting_poses")
    @classmethod
    def _unique_names(cls, poses: tuple[RestingPose, ...]) -> tuple[RestingPose, ...]:
        seen: dict[str, int] = {}
        for i, pose in enumerate(poses):
            if pose.name in seen:
                raise FieldError(
                    (i, "name"), f"duplicate pose name {pose.name!r} (also resting_poses[{seen[pose.name]}])"
                )
            seen[pose.name] = i
        return poses

    @model_validator(mode="after")
    def _one_of_each(self) -> PartFile:
        checks = [_exactly_one(self, ("mass_kg", "density_kgpm3")), _exactly_one(self, ("mesh", "shape"))]
        _raise_all([e for e in checks if e])
        return self


# --------------------------------------------------------------------------- layout files


class Plate(_File):
    """The arm's main plate: a homogeneous box whose top surface passes through the pivot."""

    length_mm: Number = Field(gt=0, description="Length along the arm [mm].")
    width_mm: Number = Field(gt=0, description="Width across the throwing plane [mm].")
    thickness_mm: Number = Field(gt=0, description="Thickness, below the top surface [mm].")
    density_kgpm3: Number = Field(gt=0, description="Density [kg/m³] (aluminium: 2700).")


class Torque(_File):
    """Actuator torque limit: the peak torque and the torque–speed curve ξ of eq (10)."""

    peak_Nm: Number = Field(gt=0, description="Largest joint torque, at standstill [N m].")
    speed_curve: tuple[tuple[Number, Number], ...] = Field(
        min_length=2,
        description="Points (fraction of theta_dot_max, fraction of peak_Nm), piecewise linear: speeds from "
        "0 to 1, increasing; torques from 1, positive, non-increasing and concave.",
    )

    @field_validator("speed_curve")
    @classmethod
    def _curve_rules(cls, pts: tuple[tuple[float, float], ...]) -> tuple[tuple[float, float], ...]:
        if pts[0][0] != 0.0:
            raise FieldError((0, 0), f"the curve must start at speed 0 (got {_num(pts[0][0])})")
        if pts[-1][0] != 1.0:
            raise FieldError((len(pts) - 1, 0), f"the curve must end at speed 1 = theta_dot_max (got {_num(pts[-1][0])})")
        if pts[0][1] != 1.0:
            raise FieldError((0, 1), f"the torque at standstill must be 1 = peak_Nm (got {_num(pts[0][1])})")
        for i in range(1, len(pts)):
            (w0, t0), (w1, t1) = pts[i - 1], pts[i]
            if w1 <= w0:
                raise FieldError((i, 0), f"speeds must increase (got {_num(w1)} after {_num(w0)})")
            if t1 <= 0:
                raise FieldError((i, 1), f"torque fractions must be > 0 (got {_num(t1)})")
            if t1 > t0:
                raise FieldError((i, 1), f"torque fractions must not increase with speed (got {_num(t1)} after {_num(t0)})")
        slopes = [(pts[i][1] - pts[i - 1][1]) / (pts[i][0] - pts[i - 1][0]) for i in range(1, len(pts))]
        for i in range(1, len(slopes)):
            if slopes[i] > slopes[i - 1] + 1e-12:
                raise FieldError(
                    (i,), "the curve must be concave (each segment no flatter than the one before): "
                    "this point lies below the line through its neighbours"
                )
        return pts


class ThrowerPlate(_File):
    """The thin plate under the part; sliding it along the arm sets the throwing radius."""

    thickness_mm: Number = Field(ge=0, description="Thickness [mm]: the part rests this far above the arm's top surface.")
    radius_min_mm: Number = Field(gt=0, description="Smallest throwing radius (part CoM from the pivot, along the arm) [mm].")
    radius_max_mm: Number = Field(gt=0, description="Largest throwing radius [mm].")

    @model_validator(mode="after")
    def _ordered(self) -> ThrowerPlate:
        if self.radius_max_mm < self.radius_min_mm:
            raise FieldError(
                ("radius_max_mm",), f"must be >= radius_min_mm ({_num(self.radius_min_mm)}) (got {_num(self.radius_max_mm)})"
            )
        return self


class Stoppers(_File):
    """The stoppers that keep the part from sliding on the thin plate."""

    height_mm: Number = Field(ge=0, description="Height above the thin plate [mm].")


class Arm(_File):
    """The one-joint arm: plate, joint limits, actuator, friction, thin plate and stoppers."""

    plate: Plate = Field(description="The arm's main plate.")
    pivot_offset_mm: Number = Field(
        default=0.0, description="Pivot position along the plate from its centre, outward positive [mm]; 0 = centrally mounted."
    )
    extra_inertia_kgm2: Number = Field(
        default=0.0, ge=0, description="Rotor/gear (and anything else not modelled) inertia reflected to the joint [kg m²]."
    )
    theta_min_deg: Number = Field(ge=-90, le=90, description="Lower joint limit [deg], within ±90.")
    theta_max_deg: Number = Field(ge=-90, le=90, description="Upper joint limit [deg], within ±90.")
    theta_dot_max_deg_s: Number = Field(gt=0, description="Joint speed limit, both directions [deg/s].")
    torque: Torque = Field(description="Actuator torque limit.")
    viscous_friction_Nms: Number = Field(default=0.0, ge=0, description="Viscous joint friction [N m s/rad].")
    thrower_plate: ThrowerPlate = Field(description="The thin plate under the part.")
    stoppers: Stoppers = Field(description="The stoppers on the thin plate.")

    @model_validator(mode="after")
    def _consistent(self) -> Arm:
        errors = []
        if self.theta_max_deg <= self.theta_min_deg:
            errors.append(FieldError(
                ("theta_max_deg",), f"must be > theta_min_deg ({_num(self.theta_min_deg)}) (got {_num(self.theta_max_deg)})"
            ))
        half = self.plate.length_mm / 2
        if abs(self.pivot_offset_mm) >= half:
            errors.append(FieldError(
                ("pivot_offset_mm",), f"the pivot must lie on the plate: |offset| < {_num(half)} (got {_num(self.pivot_offset_mm)})"
            ))
        elif self.thrower_plate.radius_max_mm > half - self.pivot_offset_mm:
            errors.append(FieldError(
                ("thrower_plate", "radius_max_mm"),
                f"must be <= {_num(half - self.pivot_offset_mm)}, the plate's outer end from the pivot "
                f"(got {_num(self.thrower_plate.radius_max_mm)})",
            ))
        _raise_all(errors)
        return self


# --------------------------------------------------------------------------- the plant (simulation only)
# How the simulated world differs from the nominal model. Only cell.sim reads
# these (through cell.task.files.load.plant_spec); the planners never do. Every
# default is a deliberate, non-zero mismatch.


class PlantTracking(_File):
    """The joint's PD compensator, added to the nominal model's feed-forward torque."""

    kp_Nm_per_rad: Number = Field(default=120.0, gt=0, description="Proportional gain [N m/rad] (finite: the arm lags).")
    kd_Nms_per_rad: Number = Field(default=3.0, ge=0, description="Derivative gain [N m s/rad].")


class PlantFriction(_File):
    """The joint's true friction, which the nominal model underestimates (it knows only its viscous term)."""

    viscous_Nms: Number = Field(default=0.12, ge=0, description="True viscous friction [N m s/rad] (the model's is arm.viscous_friction_Nms).")
    coulomb_Nm: Number = Field(default=0.5, ge=0, description="Coulomb friction [N m], unknown to the model.")
    smoothing_deg_s: Number = Field(
        default=1.0, gt=0, description="Speed [deg/s] over which the Coulomb term changes sign (tanh), so the held arm does not chatter."
    )


class PlantPartError(_File):
    """The part's true mass properties relative to the homogeneous ones the model computes from its mesh."""

    mass_factor: Number = Field(default=1.05, gt=0, description="True mass / nominal mass.")
    inertia_factor: Number = Field(
        default=1.10, gt=0, description="True inertia about the CoM / nominal inertia (independent of mass_factor)."
    )


class PlantContact(_File):
    """Contact between the part and the arm. Friction and restitution are the pair's values."""

    friction: Number = Field(default=1.2, ge=0, description="Friction coefficient between the part and the thin plate (rubber-lined: it carries the centripetal load, so the part leaves without touching the outer stopper).")
    stopper_friction: Number = Field(default=0.0, ge=0, description="Friction at the stoppers (the paper assumes none).")
    restitution: Number = Field(default=0.0, ge=0, le=1, description="Coefficient of restitution between the part and the arm.")
    stiffness_N_per_mm: Number | None = Field(
        default=50.0, gt=0, description="Contact stiffness per contact point [N/mm] (compliance); null: PyBullet's rigid contact."
    )
    damping_Ns_per_m: Number = Field(default=20.0, ge=0, description="Contact damping per contact point [N s/m] (with stiffness).")


class PlantStoppers(_File):
    """The stoppers as built (their height is arm.stoppers.height_mm)."""

    inner_clearance_mm: Number = Field(
        default=0.1, gt=0, description="Gap between the part and the inner stopper as it is put on the plate [mm] (never 0: a part "
        "touching both stoppers exactly spins up spuriously)."
    )
    outer_clearance_mm: Number = Field(
        default=2.0, gt=0, description="Gap between the part and the outer stopper [mm]. With the part bearing on the outer "
        "stopper at release (e.g. 0.1), the stopper pushes it while it rises past the edge and slows its spin by 2-6 rad/s."
    )
    thickness_mm: Number = Field(default=3.0, gt=0, description="Thickness of each stopper along the arm [mm].")


class PlantRelease(_File):
    """The release: from the planned release instant the arm brakes until it stops."""

    brake_fraction: Number = Field(default=1.0, gt=0, le=1, description="Braking torque as a fraction of the torque limit ξ(|θ̇|).")


class PlantCamera(_File):
    """The flight camera: markers on the part seen in the throwing plane."""

    rate_hz: Number = Field(default=1000.0, gt=0, description="Frame rate [Hz]; its period must be a whole number of time steps.")
    noise_mm: Number = Field(default=0.1, ge=0, description="Standard deviation of each marker coordinate [mm].")
    drop_probability: Number = Field(default=0.05, ge=0, lt=1, description="Probability that a frame is lost.")
    window_start_ms: Number = Field(default=10.0, ge=0, description="First frame after the commanded release [ms].")
    window_end_ms: Number | None = Field(
        default=None, gt=0, description="Last frame after the commanded release [ms]; null: the planned flight time."
    )
    outlier_probability: Number = Field(
        default=0.0, ge=0, lt=0.5, description="Probability that a marker seen is a gross error (a reflection, a marker "
        "taken for another) instead; the ballistic fit is robust to them (0: none, so seeded runs stay as they were)."
    )
    outlier_mm: Number = Field(default=20.0, gt=0, description="How far an outlier lies from the true marker [mm], in a random direction.")


class Plant(_File):
    """The simulated plant: integrator settings and how the world differs from the nominal model."""

    time_step_ms: Number = Field(
        default=0.5, gt=0, le=0.5,
        description="Integrator step [ms], at most 0.5 (at 1/240 s the part sinks into the 2 mm stopper and thin walls tunnel).",
    )
    solver_iterations: Annotated[int, Strict(), Field(ge=1)] = Field(default=50, description="Contact solver iterations per step.")
    settle_ms: Number = Field(default=50.0, ge=0, description="Time the part rests on the held arm before the motion [ms].")
    tracking: PlantTracking = Field(default_factory=PlantTracking, description="The joint's PD compensator.")
    joint_friction: PlantFriction = Field(default_factory=PlantFriction, description="The joint's true friction.")
    part_error: PlantPartError = Field(default_factory=PlantPartError, description="The part's true mass properties.")
    contact: PlantContact = Field(default_factory=PlantContact, description="Contact between the part and the arm.")
    stoppers: PlantStoppers = Field(default_factory=PlantStoppers, description="The stoppers as built.")
    release: PlantRelease = Field(default_factory=PlantRelease, description="Braking at release.")
    camera: PlantCamera = Field(default_factory=PlantCamera, description="The flight camera.")

    @model_validator(mode="after")
    def _camera_on_the_clock(self) -> Plant:
        steps = 1000.0 / self.camera.rate_hz / self.time_step_ms
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise FieldError(
                ("camera", "rate_hz"),
                f"the frame period must be a whole number of time steps ({_num(self.time_step_ms)} ms; got {_num(self.camera.rate_hz)} Hz)",
            )
        return self


from .schema_cell import Conveyor, Fixture, Landing, Obstacle, Pallet  # noqa: E402 (they build on the basics above)


class LayoutFile(_File):
    """A layout file (``layouts/*.yaml``): the workcell, starting with its arm."""

    name: Name = Field(description="Name of the layout.")
    gravity_mps2: Number = Field(default=9.81, gt=0, description="Gravitational acceleration [m/s²].")
    arm: Arm = Field(description="The one-joint throwing arm.")
    plant: Plant = Field(
        default_factory=Plant,
        description="The simulated plant and its deliberate mismatch with the nominal model (read only by the simulator).",
    )
    conveyor: Conveyor | None = Field(default=None, description="The conveyor that delivers parts onto the arm.")
    pallets: tuple[Pallet, ...] = Field(default=(), description="Storage pallets with rows of nests.")
    fixtures: tuple[Fixture, ...] = Field(default=(), description="Parts held fixed in the cell (assembly bases).")
    obstacles: tuple[Obstacle, ...] = Field(default=(), description="Anything else the parts must fly clear of.")
    capture: Literal["ideal", "physics"] = Field(
        default="physics",
        description="Landing model of `cell run`: ideal (the paper's assumption: a part is held where it first touches its "
        "target) or physics (the plant's contacts, with the landing section's friction and restitution).",
    )
    landing: Landing = Field(default_factory=Landing, description="Catching: contact properties and when a part counts as placed.")


from .schema_job import JobFile  # noqa: E402 (it builds on the basics above)

# Every file kind, by the name `cell schema` will export it under.
SCHEMAS: dict[str, type[BaseModel]] = {"part": PartFile, "layout": LayoutFile, "job": JobFile}

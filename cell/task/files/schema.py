"""Pydantic models of the files a user writes, and the registry of every kind (:data:`SCHEMAS`).

These models describe the FILES, not the physics (see :mod:`.fields`). They
are the one source of truth for validation and for the JSON Schema that
``cell schema`` exports (:func:`json_schema`), so every field has a
description. Models are frozen and hold tuples, not lists. Part files and
the arm are here; the rest of a layout in :mod:`.schema_cell` (pallets,
fixtures, obstacles, the conveyor, landing) and :mod:`.schema_plant` (the
simulated plant), jobs in :mod:`.schema_job`, a sweep's ranges in
:mod:`.schema_ranges`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, Field, field_validator, model_validator
from pydantic.json_schema import models_json_schema

from cell.limits import MAX_GRAVITY_MPS2, MAX_NUMBER, MAX_TIP_SPEED_MPS, MIN_GRAVITY_MPS2

from .axes import AXES, Axis
from .fields import (FieldError, FileModel, Name, Number, Positive, Text, exactly_one, format_number as _num, perpendicular,
                     raise_all, unique_names)
from .schema_cell import Conveyor, Fixture, Landing, Obstacle, Pallet
from .schema_plant import Plant, loading_steps_problem, trial_steps_problem
from .schema_shapes import HShape, TShape

# --------------------------------------------------------------------------- part files


def _not_zero(v: tuple[float, float, float]) -> tuple[float, float, float]:
    if sum(c * c for c in v) < 1e-12:
        raise ValueError("a direction must not be zero")
    return v


Vector = Annotated[tuple[Number, Number, Number], AfterValidator(_not_zero)]
_AXIS_NAMES = ", ".join(repr(a) for a in AXES)[::-1].replace(" ,", " ro ", 1)[::-1]  # '+x', '-x', … or '-z'


def _direction_error(key: str, value) -> FieldError | None:
    """The one error of a value that is neither an axis name nor a vector of three numbers (None if it is one)."""
    if isinstance(value, str):
        return None if value in AXES else FieldError((key,), f"must be one of {_AXIS_NAMES} (got {value!r})")
    if isinstance(value, (list, tuple)):
        if len(value) == 3 and all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                                   and abs(c) <= MAX_NUMBER for c in value):
            return None  # not zero: the vector's own check follows
        return FieldError((key,), f"must be a vector of 3 numbers [x, y, z] (got {len(value)} items)" if len(value) != 3
                          else f"must be a vector of 3 finite numbers [x, y, z], each at most {MAX_NUMBER:.0e} in size")
    return FieldError((key,), f"must be an axis ({_AXIS_NAMES}) or a vector [x, y, z] (got {value!r})")


class MeshRef(FileModel):
    """A mesh file of the part, in the part frame P."""

    file: Text = Field(
        min_length=1,
        description="Mesh file (OBJ, STL, PLY, ...), relative to the part file's folder; "
        "it must lie in that folder or below it.",
    )
    units: Literal["m", "mm"] = Field(description="Length unit of the mesh's vertices: m or mm. Never guessed.")



class Shape(FileModel):
    """A generated shape in the part frame P, centred on its bounding box (for box and H also its CoM)."""

    box_mm: tuple[Positive, Positive, Positive] | None = Field(
        default=None,
        description="Box edge lengths along the part's x, y, z axes [mm].",
    )
    h: HShape | None = Field(default=None, description="The letter H in the part's x–z plane, extruded along y.")
    t: TShape | None = Field(default=None, description="The letter T in the part's x–z plane (bar on top, +z), extruded along y.")

    @model_validator(mode="after")
    def _one_kind(self) -> Shape:
        raise_all([e for e in [exactly_one(self, ("box_mm", "h", "t"))] if e])
        return self


class RestingPose(FileModel):
    """One face the part can rest on, named by the part directions that point down and outward."""

    name: Name = Field(description="Name of the pose, used by jobs (e.g. flat, on_end).")
    down: Axis | Vector = Field(
        description="Part direction that points down onto the arm: an axis (+x -x +y -y +z -z) or a vector [x, y, z] "
        "in the part frame, the outward normal of the face it rests on (matched to the mesh's face within 0.5°)."
    )
    outward: Axis | Vector = Field(
        description="Part direction that points along the arm, away from the pivot: an axis or a vector; "
        "perpendicular to down (a vector within 0.5°)."
    )

    @model_validator(mode="before")
    @classmethod
    def _directions(cls, data):
        """A wrong direction is one error (not one per kind of direction it failed to be)."""
        if isinstance(data, dict):
            raise_all([_direction_error(key, data[key]) for key in ("down", "outward") if key in data])
        return data

    @model_validator(mode="after")
    def _perpendicular(self) -> RestingPose:
        perpendicular(self.down, self.outward, "outward")
        return self


class Marker(FileModel):
    """A marker on the part, seen by the flight camera."""

    name: Name = Field(description="Name of the marker.")
    position_mm: tuple[Number, Number, Number] = Field(description="Position in the part frame P [mm].")


class PartFile(FileModel):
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
        unique_names(markers, "marker", "markers")
        return markers

    @field_validator("resting_poses")
    @classmethod
    def _unique_names(cls, poses: tuple[RestingPose, ...]) -> tuple[RestingPose, ...]:
        unique_names(poses, "pose", "resting_poses")
        return poses

    @model_validator(mode="after")
    def _one_of_each(self) -> PartFile:
        checks = [exactly_one(self, ("mass_kg", "density_kgpm3")), exactly_one(self, ("mesh", "shape"))]
        raise_all([e for e in checks if e])
        return self


# --------------------------------------------------------------------------- layout files


class Plate(FileModel):
    """The arm's main plate: a homogeneous box whose top surface passes through the pivot."""

    length_mm: Number = Field(gt=0, description="Length along the arm [mm].")
    width_mm: Number = Field(gt=0, description="Width across the throwing plane [mm].")
    thickness_mm: Number = Field(gt=0, description="Thickness, below the top surface [mm].")
    density_kgpm3: Number = Field(gt=0, description="Density [kg/m³] (aluminium: 2700).")


class Torque(FileModel):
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


class ThrowerPlate(FileModel):
    """The thin plate under the part; sliding it along the arm sets the throwing radius."""

    thickness_mm: Number = Field(ge=0, description="Thickness [mm]: the part rests this far above the arm's top surface.")
    radius_min_mm: Number = Field(gt=0, description="Smallest throwing radius (part CoM from the pivot, along the arm) [mm].")
    radius_max_mm: Number = Field(gt=0, description="Largest throwing radius [mm].")
    friction: Number = Field(
        default=1.2, gt=0, description="Friction between a part and the plate's lining as the planner assumes it: the carry "
        "from the load pose keeps the part from sliding toward the outer stopper with it (the plant's is plant.contact.friction)."
    )

    @model_validator(mode="after")
    def _ordered(self) -> ThrowerPlate:
        if self.radius_max_mm < self.radius_min_mm:
            raise FieldError(
                ("radius_max_mm",), f"must be >= radius_min_mm ({_num(self.radius_min_mm)}) (got {_num(self.radius_max_mm)})"
            )
        return self


class Stoppers(FileModel):
    """The stoppers that keep the part from sliding on the thin plate."""

    height_mm: Number = Field(ge=0, description="Height above the thin plate [mm].")


class Arm(FileModel):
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
        tip = self.theta_dot_max_deg_s * math.pi / 180 * self.thrower_plate.radius_max_mm / 1000
        if tip > MAX_TIP_SPEED_MPS:
            errors.append(FieldError(
                ("theta_dot_max_deg_s",),
                f"the part would leave the arm at up to {tip:.3g} m/s at radius_max_mm (at most {MAX_TIP_SPEED_MPS:g} "
                f"m/s: the planner searches every release speed the arm can reach, see docs/input_limits.md)",
            ))
        raise_all(errors)
        return self


# --------------------------------------------------------------------------- layout files: the whole


class LayoutFile(FileModel):
    """A layout file (``layouts/*.yaml``): the workcell, starting with its arm."""

    name: Name = Field(description="Name of the layout.")
    gravity_mps2: Number = Field(default=9.81, ge=MIN_GRAVITY_MPS2, le=MAX_GRAVITY_MPS2,
                                 description=f"Gravitational acceleration [m/s²], {MIN_GRAVITY_MPS2:g} to {MAX_GRAVITY_MPS2:g}.")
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

    @model_validator(mode="after")
    def _trials_within_the_limit(self) -> LayoutFile:
        problem = trial_steps_problem(self.plant, self.landing.settle_ms if self.capture == "physics" else None)
        if problem is None and self.conveyor is not None:
            end = self.conveyor.end
            problem = loading_steps_problem(self.plant, math.hypot(end.x_mm, end.y_mm), self.arm.plate.length_mm,
                                            self.arm.stoppers.height_mm)
        if problem is not None:
            raise FieldError(*problem)
        return self


class _Kinds(Mapping):
    """Every file kind → its model, by the name `cell schema` exports it under; the job's and the ranges' models
    are imported when first asked for (reading a part or a layout builds neither)."""

    _WHERE = {"part": (__name__, "PartFile"), "layout": (__name__, "LayoutFile"),
              "job": (f"{__package__}.schema_job", "JobFile"), "ranges": (f"{__package__}.schema_ranges", "RangesFile")}

    def __getitem__(self, kind: str) -> type[BaseModel]:
        import importlib

        module, name = self._WHERE[kind]
        return getattr(importlib.import_module(module), name)

    def __iter__(self):
        return iter(self._WHERE)

    def __len__(self) -> int:
        return len(self._WHERE)

    def kind_of(self, model: type[BaseModel]) -> str | None:
        """The kind whose model ``model`` is (None: none), importing no other kind's."""
        return next((k for k, (module, name) in self._WHERE.items()
                     if model.__name__ == name and model.__module__ == module), None)


SCHEMAS: Mapping[str, type[BaseModel]] = _Kinds()


def json_schema(kind: str | None = None) -> dict:
    """The JSON Schema (draft 2020-12) of one kind of file, or of any of them (``anyOf``)."""
    if kind is not None:
        schema = SCHEMAS[kind].model_json_schema()
        schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
        return schema
    _, defs = models_json_schema([(model, "validation") for model in SCHEMAS.values()], ref_template="#/$defs/{model}")
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "cell files: a part, a layout, a job or a sweep's ranges",
        "anyOf": [{"$ref": f"#/$defs/{model.__name__}"} for model in SCHEMAS.values()],
        "$defs": defs["$defs"],
    }

"""Pydantic models of a layout file (``layouts/*.yaml``): the arm, and the whole layout (:class:`LayoutFile`).

The rest of a layout is in :mod:`.schema_cell` (pallets, fixtures, obstacles, the conveyor, landing) and
:mod:`.schema_plant` (the simulated plant). Apart from the part's models (:mod:`.schema`) so that reading a part
builds none of these (~12 ms of a fresh `cell validate` of a part file); :data:`.schema.SCHEMAS` finds them here.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from cell.limits import MAX_GRAVITY_MPS2, MAX_TIP_SPEED_MPS, MIN_GRAVITY_MPS2

from .fields import FieldError, FileModel, Name, Number, format_number as _num, raise_all
from .schema_cell import Conveyor, Fixture, Landing, Obstacle, Pallet
from .schema_plant import Plant, loading_steps_problem, trial_steps_problem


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

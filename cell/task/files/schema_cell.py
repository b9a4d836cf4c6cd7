"""File models of a workcell beyond its arm: conveyor, pallets with nest arrays, fixtures and obstacles.

Everything lies in the throwing plane: the paper's x–y plane, x right, y up,
origin at the arm's pivot, angles counter-clockwise. Bodies are taken to span
the throwing plane's depth (a planar cell). How a 3-D part sits in a planar
frame F is said with part axes, as for a resting pose on the arm: ``down`` is
the part axis along F's −y, ``along`` the one along F's +x.

Cross-item rules (unique names, nothing in the arm's way, every nest within
reach) need geometry and are checked by :mod:`cell.task.geometry.layout_checks`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, Strict, model_validator

from cell.limits import MAX_COUNT

from .axes import Axis
from .fields import FieldError, FileModel, Name, Number, Positive, Text, format_number as _num, perpendicular, raise_all

Count = Annotated[int, Strict(), Field(ge=1, le=MAX_COUNT)]  # le: 10^9 nests would fill the memory


class PlanarPose(FileModel):
    """A frame in the throwing plane: its origin and its angle."""

    x_mm: Number = Field(description="x of the origin (right of the pivot) [mm].")
    y_mm: Number = Field(description="y of the origin (above the pivot) [mm].")
    angle_deg: Number = Field(default=0.0, description="Angle of the frame's x axis from the plane's x axis, counter-clockwise [deg].")


class Orientation(FileModel):
    """How a part sits in a planar frame F, named by its axes (as a resting pose on the arm)."""

    down: Axis = Field(description="Part axis that points along −y of the frame: one of +x -x +y -y +z -z.")
    along: Axis = Field(description="Part axis that points along +x of the frame; perpendicular to down.")

    @model_validator(mode="after")
    def _perpendicular(self) -> Orientation:
        perpendicular(self.down, self.along, "along")
        return self


class Placement(Orientation):
    """A part placed in a planar frame: its part-frame origin at (x, y), the part turned by angle, axes as given."""

    x_mm: Number = Field(default=0.0, description="x of the part frame's origin in the frame [mm].")
    y_mm: Number = Field(default=0.0, description="y of the part frame's origin in the frame [mm].")
    angle_deg: Number = Field(default=0.0, description="The part (with its own planar frame) turned this much, counter-clockwise [deg].")


class Pocket(FileModel):
    """The pocket of a nest: a rectangular recess whose mouth lies on the pallet's mouth line."""

    width_mm: Positive = Field(description="Width of the mouth, along the pallet's x [mm].")
    depth_mm: Positive = Field(description="Depth below the mouth, along the pallet's −y [mm].")


class Held(Orientation):
    """The orientation a nest holds its part in, in the nest frame (x along the row of nests, y out of the mouth)."""

    angle_deg: Number = Field(default=0.0, description="The held part turned this much in the nest, counter-clockwise [deg].")


class Ledge(FileModel):
    """A support beside each nest's mouth, on the side gravity pulls the held part to.

    A shallow pocket holds only the end of a long part: its centre of mass is
    outside the mouth, and without a ledge under it the part tips out (it does
    in the simulated plant). The ledge is a rectangle from the pocket's floor to
    ``length_mm`` out of the mouth, from ``face_mm`` off the nest's centre line to
    the outside of the wall beside the pocket (it lines the pocket on that side,
    so the part lies flat along it); the part at its goal stands just clear of it.
    It belongs to the nest: a throw into the nest must only not touch it.
    """

    side: Literal["+x", "-x"] = Field(description="Side of the mouth, along the pallet's x, that carries the ledge.")
    face_mm: Positive = Field(description="Distance of the ledge's face from the nest's centre line [mm] (the held part's half-width plus a gap).")
    length_mm: Positive = Field(description="How far the ledge reaches out of the mouth [mm] (beyond the held part's centre of mass).")


class Nests(FileModel):
    """A row of identical nests along the pallet's x axis, centred on the pallet frame's origin."""

    count: Count = Field(default=1, description="Number of nests in the row.")
    pitch_mm: Positive | None = Field(default=None, description="Distance between neighbouring nests [mm]; required for count > 1.")
    pocket: Pocket = Field(description="Each nest's pocket.")
    holds: Held = Field(description="The orientation each nest holds its part in.")
    catch_mm: Number = Field(
        default=1.0, ge=0,
        description="At the goal the part, centred across the mouth, is this far above the pocket floor [mm] "
        "(the catch: the goal pose itself must not touch the pallet).",
    )
    ledge: Ledge | None = Field(default=None, description="A support beside each mouth under the held part (none: the pocket alone).")


class Pallet(FileModel):
    """A storage pallet: a row of nests in a block, its mouths facing the pallet frame's +y."""

    name: Name = Field(description="Name of the pallet, used by jobs (sort rules) and in messages.")
    pose: PlanarPose = Field(
        description="X_WP: the pallet frame in the plane. Origin at the centre of the mouth line, x along the row, "
        "y out of the mouths."
    )
    nests: Nests = Field(description="The row of nests.")
    wall_mm: Positive = Field(default=6.0, description="Thickness of the end walls [mm] (between nests: pitch − pocket width).")
    floor_mm: Positive = Field(default=8.0, description="Thickness of the floor below the pockets [mm].")

    @model_validator(mode="after")
    def _row(self) -> Pallet:
        n = self.nests
        errors = []
        if n.ledge is not None and n.ledge.face_mm >= n.pocket.width_mm / 2:
            errors.append(FieldError(
                ("nests", "ledge", "face_mm"),
                f"must be < half the pocket's width ({_num(n.pocket.width_mm / 2)}): the ledge's face lies inside the mouth "
                f"(got {_num(n.ledge.face_mm)})",
            ))
        if n.count > 1 and n.pitch_mm is None:
            errors.append(FieldError(("nests", "pitch_mm"), f"required key missing (count is {n.count})"))
        elif n.count > 1 and n.pitch_mm <= n.pocket.width_mm:
            errors.append(FieldError(
                ("nests", "pitch_mm"),
                f"must be > pocket.width_mm ({_num(n.pocket.width_mm)}) to leave a wall between nests (got {_num(n.pitch_mm)})",
            ))
        raise_all(errors)
        return self


class Conveyor(FileModel):
    """The conveyor that delivers parts onto the arm."""

    rate_per_min: Positive = Field(description="Parts delivered per minute.")
    load_angle_deg: Number = Field(default=0.0, description="Arm angle while a part is set down on it [deg].")
    radius_mm: Positive = Field(description="Where the part is set down: its CoM's distance from the pivot along the arm [mm].")
    end: PlanarPose = Field(
        description="The belt's discharge end: the end of its top surface; angle: the direction the belt runs away from the arm."
    )
    length_mm: Positive = Field(default=400.0, description="Length of the belt [mm].")
    thickness_mm: Positive = Field(default=40.0, description="Thickness of the belt's body below its top surface [mm].")
    buffer: Annotated[int, Strict(), Field(ge=0, le=10_000)] = Field(
        default=4, description="Parts that may wait at the belt's end while the arm is busy; a longer queue stops the run "
        "(the conveyor outruns the arm) with the rate the cell can sustain.",
    )


class Fixture(FileModel):
    """A part held fixed in the cell, e.g. the base an assembly is built on."""

    name: Name = Field(description="Name of the fixture, used by jobs (assembly targets) and in messages.")
    part: Text = Field(min_length=1, description="The part file, relative to this layout file; inside the project.")
    pose: Placement = Field(description="Where the part frame sits in the plane, and how the part is turned.")


class Obstacle(FileModel):
    """Anything else in the cell, as a rectangle."""

    name: Name = Field(description="Name of the obstacle, used in messages.")
    size_mm: tuple[Positive, Positive] = Field(description="Extents along the obstacle frame's x and y [mm].")
    pose: PlanarPose = Field(description="The obstacle frame: origin at the rectangle's centre.")


class Landing(FileModel):
    """How a thrown part is caught, and when it counts as placed."""

    friction: Number = Field(default=0.8, ge=0, description="Friction of pallets, fixtures and placed parts against a landing part (the pair's value).")
    restitution: Number = Field(default=0.0, ge=0, le=1, description="Restitution of pallets, fixtures and placed parts (the pair's value; <= 0.2 catches).")
    stiffness_N_per_mm: Positive | None = Field(
        default=35.0, description="Contact stiffness of what a part lands on, per contact point [N/mm] (null: PyBullet's rigid "
        "contact, against which parts bounce out of their nests)."
    )
    damping_Ns_per_m: Number = Field(default=150.0, ge=0, description="Contact damping per contact point [N s/m] (over-damped for a 30 g part at 35 N/mm).")
    position_tolerance_mm: Positive = Field(default=5.0, description="A part at rest within this of its goal (or of its place on its mate) is placed [mm].")
    angle_tolerance_deg: Positive = Field(default=2.0, le=180, description="... turned in the throwing plane by at most this from its goal orientation [deg], at most 180 (any turn) ...")
    tilt_tolerance_deg: Positive = Field(default=5.0, le=90, description="... and tilted out of the plane by at most this [deg], at most 90 (no throw commands it).")
    settle_ms: Positive = Field(default=600.0, description="How long after the planned flight time the landing is simulated [ms].")
    rest_speed_mm_s: Positive = Field(default=5.0, description="A part slower than this over the last 50 ms is at rest [mm/s].")

"""File models of a workcell beyond its arm: conveyor, pallets with nest arrays, fixtures and obstacles.

Everything lies in the throwing plane: the paper's x–y plane, x right, y up,
origin at the arm's pivot, angles counter-clockwise. Bodies are taken to span
the throwing plane's depth (a planar cell). How a 3-D part sits in a planar
frame F is said with part axes, as for a resting pose on the arm: ``down`` is
the part axis along F's −y, ``along`` the one along F's +x.

Cross-item rules (unique names, nothing in the arm's way, every nest within
reach) need geometry and are checked by :func:`cell.task.scene.check_layout`.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, Strict, model_validator

from .schema import _AXES, Axis, FieldError, Name, Number, Positive, Text, _File, _raise_all, format_number as _num

Count = Annotated[int, Strict(), Field(ge=1)]


class PlanarPose(_File):
    """A frame in the throwing plane: its origin and its angle."""

    x_mm: Number = Field(description="x of the origin (right of the pivot) [mm].")
    y_mm: Number = Field(description="y of the origin (above the pivot) [mm].")
    angle_deg: Number = Field(default=0.0, description="Angle of the frame's x axis from the plane's x axis, counter-clockwise [deg].")


class Orientation(_File):
    """How a part sits in a planar frame F, named by its axes (as a resting pose on the arm)."""

    down: Axis = Field(description="Part axis that points along −y of the frame: one of +x -x +y -y +z -z.")
    along: Axis = Field(description="Part axis that points along +x of the frame; perpendicular to down.")

    @model_validator(mode="after")
    def _perpendicular(self) -> Orientation:
        if self.down[1] == self.along[1]:
            allowed = ", ".join(a for a in _AXES if a[1] != self.down[1])
            raise FieldError(("along",), f"must be perpendicular to down ({self.down}): one of {allowed}")
        return self


class Placement(Orientation):
    """A part placed in a planar frame: its part-frame origin at (x, y), the part turned by angle, axes as given."""

    x_mm: Number = Field(default=0.0, description="x of the part frame's origin in the frame [mm].")
    y_mm: Number = Field(default=0.0, description="y of the part frame's origin in the frame [mm].")
    angle_deg: Number = Field(default=0.0, description="The part (with its own planar frame) turned this much, counter-clockwise [deg].")


class Pocket(_File):
    """The pocket of a nest: a rectangular recess whose mouth lies on the pallet's mouth line."""

    width_mm: Positive = Field(description="Width of the mouth, along the pallet's x [mm].")
    depth_mm: Positive = Field(description="Depth below the mouth, along the pallet's −y [mm].")


class Held(Orientation):
    """The orientation a nest holds its part in, in the nest frame (x along the row of nests, y out of the mouth)."""

    angle_deg: Number = Field(default=0.0, description="The held part turned this much in the nest, counter-clockwise [deg].")


class Nests(_File):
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


class Pallet(_File):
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
        if n.count > 1 and n.pitch_mm is None:
            errors.append(FieldError(("nests", "pitch_mm"), f"required key missing (count is {n.count})"))
        elif n.count > 1 and n.pitch_mm <= n.pocket.width_mm:
            errors.append(FieldError(
                ("nests", "pitch_mm"),
                f"must be > pocket.width_mm ({_num(n.pocket.width_mm)}) to leave a wall between nests (got {_num(n.pitch_mm)})",
            ))
        _raise_all(errors)
        return self


class Conveyor(_File):
    """The conveyor that delivers parts onto the arm."""

    rate_per_min: Positive = Field(description="Parts delivered per minute.")
    load_angle_deg: Number = Field(default=0.0, description="Arm angle while a part is set down on it [deg].")
    radius_mm: Positive = Field(description="Where the part is set down: its CoM's distance from the pivot along the arm [mm].")
    end: PlanarPose = Field(
        description="The belt's discharge end: the end of its top surface; angle: the direction the belt runs away from the arm."
    )
    length_mm: Positive = Field(default=400.0, description="Length of the belt [mm].")
    thickness_mm: Positive = Field(default=40.0, description="Thickness of the belt's body below its top surface [mm].")


class Fixture(_File):
    """A part held fixed in the cell, e.g. the base an assembly is built on."""

    name: Name = Field(description="Name of the fixture, used by jobs (assembly targets) and in messages.")
    part: Text = Field(min_length=1, description="The part file, relative to this layout file; inside the project.")
    pose: Placement = Field(description="Where the part frame sits in the plane, and how the part is turned.")


class Obstacle(_File):
    """Anything else in the cell, as a rectangle."""

    name: Name = Field(description="Name of the obstacle, used in messages.")
    size_mm: tuple[Positive, Positive] = Field(description="Extents along the obstacle frame's x and y [mm].")
    pose: PlanarPose = Field(description="The obstacle frame: origin at the rectangle's centre.")

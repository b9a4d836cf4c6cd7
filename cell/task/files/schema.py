"""Pydantic models of the files a user writes, and the registry of every kind (:data:`SCHEMAS`).

These models describe the FILES, not the physics (see :mod:`.fields`). They
are the one source of truth for validation and for the JSON Schema that
``cell schema`` exports (:func:`json_schema`), so every field has a
description. Models are frozen and hold tuples, not lists. Part files are
here; layouts in :mod:`.schema_layout` (the arm and the whole), with the rest
of a layout in :mod:`.schema_cell` (pallets, fixtures, obstacles, the
conveyor, landing) and :mod:`.schema_plant` (the simulated plant); jobs in
:mod:`.schema_job`, a sweep's ranges in :mod:`.schema_ranges`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, Field, field_validator, model_validator
from pydantic.json_schema import models_json_schema

from cell.limits import MAX_NUMBER

from .axes import AXES, Axis
from .fields import (FieldError, FileModel, Name, Number, Positive, Text, exactly_one, perpendicular,
                     raise_all, unique_names)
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


class _Kinds(Mapping):
    """Every file kind → its model, by the name `cell schema` exports it under; the layout's, the job's and the
    ranges' models are imported when first asked for (reading a part builds none of them, a layout neither of the
    last two)."""

    _WHERE = {"part": (__name__, "PartFile"), "layout": (f"{__package__}.schema_layout", "LayoutFile"),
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

_LAYOUT_MODELS = ("LayoutFile", "Arm", "Plate", "Torque", "ThrowerPlate", "Stoppers")


def __getattr__(name: str):
    """The layout's models, where they were before :mod:`.schema_layout` (imported when first asked for)."""
    if name in _LAYOUT_MODELS:
        from . import schema_layout

        return getattr(schema_layout, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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

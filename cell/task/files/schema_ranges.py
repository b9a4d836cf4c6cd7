"""The ``--ranges FILE`` of ``cell sweep``: the parameters a sweep varies, their default ranges, and the file.

.. code-block:: yaml

    ranges:
      part_mass_factor: {low: 0.8, high: 1.2}   # a range
      camera_noise_mm: 0.2                        # a pinned value (low = high)

Parameters not named keep their default range. Errors are the loader's:
``file:line:col: ranges.<name>.low: ...``, with did-you-mean for a misspelt name.
How a draw changes the plant is :func:`cell.sweep.ranges.perturbed`: every
parameter changes the plant only, never the nominal model. Factors multiply
the layout's value; ``_mm`` names are offsets or values in mm.

Default ranges (the uncertainty of a cell built to the paper's description,
measured with ordinary tools):

=========================  ==============  =============================================================
parameter                  default range   what it changes
=========================  ==============  =============================================================
part_mass_factor           0.90 – 1.10     the part's mass (on top of the layout's part_error)
part_inertia_factor        0.85 – 1.15     the part's inertia about its CoM
plate_friction_factor      0.85 – 1.15     friction between the part and the arm's thin plate
stopper_friction           0.0 – 0.15      friction on the stoppers (the paper assumes none)
stopper_height_offset_mm   −0.3 – +0.3     the plant's stopper height against the model's
kp_factor, kd_factor       0.8 – 1.25      the joint's PD gains
joint_viscous_factor       0.5 – 2.0       the joint's viscous friction
joint_coulomb_factor       0.5 – 1.5       the joint's Coulomb friction
camera_noise_mm            0.05 – 0.3      marker noise (1 σ, per coordinate)
camera_drop_probability    0.0 – 0.15      frames lost
camera_outlier_probability 0.0 – 0.02      marker positions seen 20 mm off (gross errors the robust fit rejects)
landing_friction_factor    1.0 – 1.25      friction of the nests' liners (see below)
=========================  ==============  =============================================================

The liners' friction is drawn from the layout's value *up*: the layout states
the friction its nests are designed for (a minimum the liner must meet), and
below it a nest may not hold its part — in the paper cell the block in
pallet_A (at 30° to the horizontal, its CoM outside the mouth) creeps out when
the liner's friction is below 0.76 (against 0.8 stated), a threshold
``cell sweep --ranges`` with a wider range finds (see docs/sweep.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

from pydantic import Field, create_model, model_validator

from .fields import FieldError, FileModel, Number, in_range, raise_all


@dataclass(frozen=True)
class Range:
    """A parameter drawn uniformly in [low, high] (low == high pins it)."""

    name: str
    low: float
    high: float
    doc: str = ""
    source: str = field(default="", compare=False)  # the ranges file that set it ("": the default range)
    marks: Any = field(default=None, compare=False, repr=False)  # that file's marks (for file:line:col)

    def at(self, u: float) -> float:
        """The value at the unit-interval coordinate ``u``."""
        return float(self.low + (self.high - self.low) * u)


DEFAULT_RANGES: tuple[Range, ...] = (
    Range("part_mass_factor", 0.90, 1.10, "the part's mass"),
    Range("part_inertia_factor", 0.85, 1.15, "the part's inertia about its CoM"),
    Range("plate_friction_factor", 0.85, 1.15, "part–plate friction"),
    Range("stopper_friction", 0.0, 0.15, "part–stopper friction"),
    Range("stopper_height_offset_mm", -0.3, 0.3, "plant stopper height minus the model's"),
    Range("kp_factor", 0.8, 1.25, "joint P gain"),
    Range("kd_factor", 0.8, 1.25, "joint D gain"),
    Range("joint_viscous_factor", 0.5, 2.0, "joint viscous friction"),
    Range("joint_coulomb_factor", 0.5, 1.5, "joint Coulomb friction"),
    Range("camera_noise_mm", 0.05, 0.3, "marker noise, 1 sigma"),
    Range("camera_drop_probability", 0.0, 0.15, "frames lost"),
    Range("camera_outlier_probability", 0.0, 0.02, "marker positions seen far off"),
    Range("landing_friction_factor", 1.0, 1.25, "nest liner friction"),
)
PARAMETERS = {r.name: r for r in DEFAULT_RANGES}


PROBABILITIES = ("camera_drop_probability", "camera_outlier_probability")
NON_NEGATIVE = ("stopper_friction", "camera_noise_mm", *PROBABILITIES)


class Interval(FileModel):
    """A range [low, high] to draw a parameter from uniformly; a bare number pins it (low = high)."""

    low: Number = Field(description="The lowest value drawn (in the parameter's unit: a factor, mm, or none).")
    high: Number = Field(description="The highest value drawn.")

    @model_validator(mode="before")
    @classmethod
    def _pinned(cls, value):  # a bare number pins the parameter: checked once, so one error for one bad number
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if not math.isfinite(value):
                raise ValueError(f"must be a finite number (got {value})")
            return {"low": in_range(float(value)), "high": float(value)}
        return value

    @model_validator(mode="after")
    def _ordered(self):
        if self.low > self.high:
            raise FieldError(("low",), f"is above high ({self.low:g} > {self.high:g})")
        return self


def _physical(table):
    """Values the plant can have: factors above 0, frictions and noise not negative, probabilities below 1."""
    errors = []
    for name in PARAMETERS:
        entry = getattr(table, name)
        if entry is None:
            continue
        if name.endswith("_factor") and entry.low <= 0:
            errors.append(FieldError((name, "low"), f"a factor must be above 0 (got {entry.low:g})"))
        if name in NON_NEGATIVE and entry.low < 0:
            errors.append(FieldError((name, "low"), f"must not be negative (got {entry.low:g})"))
        if name in PROBABILITIES and entry.high >= 1:
            errors.append(FieldError((name, "high"), f"a probability must be below 1 (got {entry.high:g})"))
    raise_all(errors)
    return table


RangeTable = create_model("RangeTable", __base__=FileModel, __validators__={"physical": model_validator(mode="after")(_physical)},
                          **{r.name: (Optional[Interval], Field(None, description=f"{r.doc} (default {r.low:g} to {r.high:g})"))
                             for r in DEFAULT_RANGES})


class RangesFile(FileModel):
    """A sweep's ranges file: the parameters whose default ranges it changes."""

    ranges: RangeTable = Field(description="Parameter name → {low, high} or a pinned value; the rest keep their defaults.")  # type: ignore[valid-type]


"""The ``--ranges FILE`` of ``cell sweep``: YAML that narrows, widens or pins the default ranges.

.. code-block:: yaml

    ranges:
      part_mass_factor: {low: 0.8, high: 1.2}   # a range
      camera_noise_mm: 0.2                        # a pinned value (low = high)

Parameters not named keep their default range. Errors are the loader's:
``file:line:col: ranges.<name>.low: ...``, with did-you-mean for a misspelt name.
"""

from __future__ import annotations

import math
from typing import Optional

from pydantic import Field, create_model, model_validator

from cell.task.files.load import load_file
from cell.task.files.schema import FieldError, Number, _File, _in_range, _raise_all

from cell.sweep.ranges import DEFAULT_RANGES, PARAMETERS, Range

PROBABILITIES = ("camera_drop_probability", "camera_outlier_probability")
NON_NEGATIVE = ("stopper_friction", "camera_noise_mm", *PROBABILITIES)


class Interval(_File):
    """A range [low, high] to draw a parameter from uniformly; a bare number pins it (low = high)."""

    low: Number = Field(description="The lowest value drawn (in the parameter's unit: a factor, mm, or none).")
    high: Number = Field(description="The highest value drawn.")

    @model_validator(mode="before")
    @classmethod
    def _pinned(cls, value):  # a bare number pins the parameter: checked once, so one error for one bad number
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if not math.isfinite(value):
                raise ValueError(f"must be a finite number (got {value})")
            return {"low": _in_range(float(value)), "high": float(value)}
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
    _raise_all(errors)
    return table


RangeTable = create_model("RangeTable", __base__=_File, __validators__={"physical": model_validator(mode="after")(_physical)},
                          **{r.name: (Optional[Interval], Field(None, description=f"{r.doc} (default {r.low:g} to {r.high:g})"))
                             for r in DEFAULT_RANGES})


class RangesFile(_File):
    """A sweep's ranges file: the parameters whose default ranges it changes."""

    ranges: RangeTable = Field(description="Parameter name → {low, high} or a pinned value; the rest keep their defaults.")  # type: ignore[valid-type]


def load_ranges(path=None) -> tuple[Range, ...]:
    """The ranges a sweep draws from: the defaults, changed by ``path`` (None: the defaults)."""
    if path is None:
        return DEFAULT_RANGES
    table = load_file(path, RangesFile).data.ranges
    return tuple(r if getattr(table, r.name) is None else Range(r.name, getattr(table, r.name).low, getattr(table, r.name).high, r.doc)
                 for r in DEFAULT_RANGES)

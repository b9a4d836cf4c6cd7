"""The ``--ranges FILE`` of ``cell sweep``: YAML that narrows, widens or pins the default ranges.

.. code-block:: yaml

    ranges:
      part_mass_factor: {low: 0.8, high: 1.2}   # a range
      camera_noise_mm: 0.2                        # a pinned value (low = high)

Parameters not named keep their default range. Errors are the loader's:
``file:line:col: ranges.<name>.low: ...``, with did-you-mean for a misspelt name.
"""

from __future__ import annotations

from typing import Optional

from pydantic import create_model, model_validator

from cell.task.errors import CellInputError
from cell.task.load import load_file
from cell.task.schema import _File, Number

from .ranges import DEFAULT_RANGES, PARAMETERS, Range


class Interval(_File):
    low: Number
    high: Number

    @model_validator(mode="before")
    @classmethod
    def _pinned(cls, value):  # a bare number pins the parameter
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return {"low": float(value), "high": float(value)}
        return value

    @model_validator(mode="after")
    def _ordered(self):
        if self.low > self.high:
            raise ValueError(f"low ({self.low:g}) is above high ({self.high:g})")
        return self


RangeTable = create_model("RangeTable", __base__=_File, **{name: (Optional[Interval], None) for name in PARAMETERS})


class RangesFile(_File):
    ranges: RangeTable  # type: ignore[valid-type]


def load_ranges(path=None) -> tuple[Range, ...]:
    """The ranges a sweep draws from: the defaults, changed by ``path`` (None: the defaults)."""
    if path is None:
        return DEFAULT_RANGES
    table = load_file(path, RangesFile).data.ranges
    out = []
    for r in DEFAULT_RANGES:
        entry = getattr(table, r.name)
        out.append(r if entry is None else Range(r.name, entry.low, entry.high, r.doc))
    for r in out:
        if r.name.endswith("_factor") and r.low <= 0:
            raise CellInputError(f"{path}: ranges.{r.name}: a factor must stay above 0 (got low {r.low:g})")
        if (r.name == "stopper_friction" or r.name.startswith("camera")) and r.low < 0:
            raise CellInputError(f"{path}: ranges.{r.name}: must not be negative (got low {r.low:g})")
        if r.name in ("camera_drop_probability", "camera_outlier_probability") and r.high >= 1:
            raise CellInputError(f"{path}: ranges.{r.name}: must be below 1 (got high {r.high:g})")
    return tuple(out)

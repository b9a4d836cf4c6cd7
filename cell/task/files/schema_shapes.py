"""File models of the generated H and T shapes (see :class:`cell.task.files.schema.Shape`).

Both are plates of letters: the outline lies in the part's x–z plane (x across
the letter, z up the letter) and is extruded along y by ``thickness_mm``,
centred on the bounding box. With the resting pose ``{down: -z, outward: +x}``
the throwing plane shows the letter as written. Sizes are in mm, as in the file.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from .fields import FieldError, FileModel, Positive, format_number as _num, raise_all


class HShape(FileModel):
    """The letter H: two legs along z joined by a crossbar centred on the legs' height."""

    width_mm: Positive = Field(description="Overall width along x, outside of one leg to the outside of the other [mm].")
    height_mm: Positive = Field(description="Overall height along z (the legs' length) [mm].")
    thickness_mm: Positive = Field(description="Thickness along y, out of the letter's plane [mm].")
    leg_mm: Positive = Field(description="Width of each leg along x [mm].")
    bar_mm: Positive = Field(description="Height of the crossbar along z [mm]; the gaps above and below it are equal.")

    @model_validator(mode="after")
    def _fits(self) -> HShape:
        errors = []
        if 2 * self.leg_mm >= self.width_mm:
            errors.append(FieldError(("leg_mm",), f"two legs must leave a gap: must be < width_mm / 2 = {_num(self.width_mm / 2)} "
                                                  f"(got {_num(self.leg_mm)})"))
        if self.bar_mm >= self.height_mm:
            errors.append(FieldError(("bar_mm",), f"must be < height_mm ({_num(self.height_mm)}) (got {_num(self.bar_mm)})"))
        raise_all(errors)
        return self


class TShape(FileModel):
    """The letter T: a bar along x on top (+z) and a stem below it, centred on x."""

    width_mm: Positive = Field(description="Width of the bar along x [mm].")
    height_mm: Positive = Field(description="Overall height along z, bar and stem [mm].")
    thickness_mm: Positive = Field(description="Thickness along y, out of the letter's plane [mm].")
    bar_mm: Positive = Field(description="Height of the bar along z [mm].")
    stem_mm: Positive = Field(description="Width of the stem along x [mm].")

    @model_validator(mode="after")
    def _fits(self) -> TShape:
        errors = []
        if self.stem_mm >= self.width_mm:
            errors.append(FieldError(("stem_mm",), f"must be < width_mm ({_num(self.width_mm)}) (got {_num(self.stem_mm)})"))
        if self.bar_mm >= self.height_mm:
            errors.append(FieldError(("bar_mm",), f"must be < height_mm ({_num(self.height_mm)}) (got {_num(self.bar_mm)})"))
        raise_all(errors)
        return self

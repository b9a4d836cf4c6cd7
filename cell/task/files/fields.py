"""What every file model is built of: the base model, strict scalars, and errors that name their field.

These models describe the FILES, not the physics: keys carry their units as
the user writes them (``length_mm``, ``theta_max_deg``), and the conversion
to SI happens once, where a spec enters the model (:mod:`.nominal`, the
scene, :mod:`cell.sim.settings`). Cross-field checks raise
:class:`FieldError` (or several at once, :class:`FieldErrors`), which names
the offending field relative to the model that raised it; the loader uses
that path to point the message at the right ``file:line:col``.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, Strict, model_validator

from cell.limits import MAX_LENGTH_MM, MAX_NUMBER, MIN_NUMBER

from .axes import PERPENDICULAR_TOL_DEG, direction, perpendicular_to, show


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


def raise_all(errors: list[FieldError | None]) -> None:
    """Raise the errors found (None entries are checks that passed): one as itself, several together."""
    errors = [e for e in errors if e is not None]
    if len(errors) == 1:
        raise errors[0]
    if errors:
        raise FieldErrors(errors)


class FileModel(BaseModel):
    """Base of every file model: immutable, unknown keys rejected, finite numbers, lengths that fit a workcell.

    Every key whose name ends in ``_mm`` is a length (the house's units-in-names
    rule), and no length in a cell exceeds :data:`~cell.limits.MAX_LENGTH_MM`.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, defer_build=True)

    @model_validator(mode="after")
    def _lengths_fit_a_cell(self):
        errors = []
        for name, value in self:
            if not name.endswith("_mm"):
                continue
            items = [((name,), value)] if not isinstance(value, tuple) else [((name, i), v) for i, v in enumerate(value)]
            for path, x in items:
                if isinstance(x, float) and abs(x) > MAX_LENGTH_MM:
                    errors.append(FieldError(path, f"out of range: lengths in a workcell are at most {MAX_LENGTH_MM:.0f} mm "
                                                   f"(100 m) in magnitude (got {_e(x)})"))
        raise_all(errors)
        return self


def in_range(x: float) -> float:
    """Every number of a file: 0, or between MIN_NUMBER and MAX_NUMBER in magnitude (see cell.limits)."""
    if x != 0 and not MIN_NUMBER <= abs(x) <= MAX_NUMBER:
        raise ValueError(f"out of range: numbers in cell files are 0 or between {_e(MIN_NUMBER)} and {_e(MAX_NUMBER)} "
                         f"in magnitude (got {_e(x)})")
    return x


def _e(x: float) -> str:
    """``1e9``, ``1e-12``, ``2.5e300``: a number far from 1 as it is written."""
    return f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


# Strict scalars: YAML already typed them, so "18" or `yes` is not a number.
Number = Annotated[float, Strict(), AfterValidator(in_range)]
Positive = Annotated[float, Strict(), Field(gt=0), AfterValidator(in_range)]
Text = Annotated[str, Strict()]
Name = Annotated[str, Strict(), Field(pattern=r"^[A-Za-z0-9_.\-]+$", min_length=1)]


def exactly_one(model: BaseModel, names: tuple[str, ...]) -> FieldError | None:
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


def unique_names(items, noun: str, field: str) -> None:
    """Raise the FieldError of the first item whose ``name`` an earlier one has (``noun``: what messages call it,
    ``field``: the list's key, for the ``also field[i]`` that points at the first)."""
    seen: dict[str, int] = {}
    for i, item in enumerate(items or ()):
        if item.name in seen:
            raise FieldError((i, "name"), f"duplicate {noun} name {item.name!r} (also {field}[{seen[item.name]}])")
        seen[item.name] = i


def perpendicular(down, other, field: str) -> None:
    """Raise the FieldError of a direction ``other`` (the key ``field``) that is not perpendicular to ``down``.

    Axis names must differ in their letter; vectors (:data:`~.axes.Direction`) must be within
    :data:`~.axes.PERPENDICULAR_TOL_DEG` of perpendicular.
    """
    if not isinstance(down, str) or not isinstance(other, str):
        off = float(np.degrees(np.arcsin(min(1.0, abs(direction(down) @ direction(other))))))
        if off > PERPENDICULAR_TOL_DEG:
            raise FieldError((field,), f"must be perpendicular to down ({show(down)}): it is {off:.2f}° off "
                                       f"(at most {PERPENDICULAR_TOL_DEG:g}°)")
        return
    if down[1] == other[1]:
        allowed = ", ".join(perpendicular_to(down))
        raise FieldError((field,), f"must be perpendicular to down ({down}): one of {allowed}")

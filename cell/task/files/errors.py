"""Input errors for users: one line each, ``file:line:col: field.path: what is wrong``.

:class:`CellInputError` is the only exception the task front end raises for
bad input; :func:`validation_messages` turns pydantic's errors into short,
readable lines that point into the file.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Iterable, Sequence
from typing import Any

from pydantic import BaseModel, ValidationError

from cell.limits import MAX_ERRORS

from .fields import FieldError, FieldErrors, format_number
from .marked_yaml import FieldPath, Mark, Marks


class CellInputError(Exception):
    """Bad input: a file that is missing, unreadable, not YAML or not valid.

    Attributes
    ----------
    errors : list of str — every problem found, each a full one-line message
        (``layouts/paper_cell.yaml:12:5: arm.torque.peak_Nm: must be > 0 (got -3)``).
    """

    def __init__(self, errors: str | Sequence[str]) -> None:
        self.errors: list[str] = [errors] if isinstance(errors, str) else list(errors)
        super().__init__("\n".join(self.errors))

    def __str__(self) -> str:
        return "\n".join(self.errors)


class CellWarning(UserWarning):
    """A value that is valid but implausible for the cell it is in (a part the arm cannot hold, a tolerance that
    accepts anything): one line ``file:line:col: field: warning: why``. ``--strict`` makes it an error (exit 2)."""


def warn(source: str, mark: Mark | None, path: FieldPath, what: str) -> None:
    """Warn (:class:`CellWarning`) about the value at ``path``; with ``--strict`` this raises it."""
    import warnings

    warnings.warn(CellWarning(message(source, mark, path, f"warning: {what}")), stacklevel=2)


def capped(source: str, lines: Sequence[str], limit: int = MAX_ERRORS) -> list[str]:
    """The first ``limit`` problem lines of a file, and one line counting the rest."""
    if len(lines) <= limit:
        return list(lines)
    return [*lines[:limit], f"{source}: ... and {len(lines) - limit} more problems (the first {limit} are listed)"]


def referred(lines: Sequence[str], source: str, mark: Mark, path: FieldPath) -> list[str]:
    """Problems of a file that ``source`` refers to at ``path``: each its own line, the reference at its end.

    ``parts/h.yaml:3:11: mass_kg: must be > 0 (got -1) (from tasks/job.yaml:6:9: parts[0])``: the problem's
    place comes first (where an editor jumps), one line per problem, however deep the chain of references.
    """
    return [f"{line} (from {source}:{mark}: {format_path(path)})" for line in lines]


def format_path(path: Iterable[str | int]) -> str:
    """``("resting_poses", 0, "down")`` → ``"resting_poses[0].down"``."""
    out = ""
    for p in path:
        if not isinstance(p, int) and (not p.isprintable() or not p):
            p = repr(p)  # a key like "\r" must not break the error's one line
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def message(source: str, mark: Mark | None, path: FieldPath, what: str) -> str:
    """One error line: ``source[:line:col]: [field.path: ]what``."""
    where = f"{source}:{mark}" if mark is not None else source
    field = format_path(path)
    return f"{where}: {field}: {what}" if field else f"{where}: {what}"


def did_you_mean(word: str, choices: Sequence[str], noun: str = "allowed") -> str:
    """``"did you mean 'peak_Nm'? allowed: peak_Nm, speed_curve"`` (the first part if a match is close)."""
    import difflib  # (here: only a misspelt name needs it)

    choices = list(choices)
    # difflib is quadratic in the word: a 100 000-character --pose is close to nothing
    close = difflib.get_close_matches(word, choices[:1000], n=1, cutoff=0.6) if len(word) <= 200 else []
    shown = ", ".join(clip(str(c), 40) for c in choices[:10]) + (f", ... ({len(choices)} in all)" if len(choices) > 10 else "")
    listed = f"{noun}: {shown}"
    return f"did you mean {close[0]!r}? {listed}" if close else listed


def show(value: Any) -> str:
    """A value as the user wrote it, for ``(got ...)``."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return "a list"
    return clip(repr(value))


def clip(text: str, limit: int = 80) -> str:
    """``text``, or its start and its length when longer than ``limit`` (a message stays readable)."""
    return text if len(text) <= limit else f"{text[:limit - 20]}... ({len(text)} characters)"


def _num(x: Any) -> str:
    return format_number(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else str(x)


def _unwrap(ann: Any) -> Any:
    """Strip Annotated[...] and Optional[...] from an annotation."""
    while True:
        origin = typing.get_origin(ann)
        if origin is typing.Annotated:
            ann = typing.get_args(ann)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(ann) if a is not type(None)]
            if len(args) != 1:
                return ann
            ann = args[0]
        else:
            return ann


def model_at(root: type[BaseModel], path: FieldPath) -> type[BaseModel] | None:
    """The model class that validates the mapping at ``path`` (None if it is not a model)."""
    ann: Any = root
    for p in path:
        ann = _unwrap(ann)
        if isinstance(p, str):
            if not (isinstance(ann, type) and issubclass(ann, BaseModel)) or p not in ann.model_fields:
                return None
            ann = ann.model_fields[p].annotation
        else:
            args = typing.get_args(ann)
            if typing.get_origin(ann) is list and args:
                ann = args[0]
            elif typing.get_origin(ann) is tuple and args:
                ann = args[0] if len(args) == 2 and args[1] is Ellipsis else args[min(p, len(args) - 1)]
            else:
                return None
    ann = _unwrap(ann)
    return ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None


_KIND = {
    "float_type": "a number", "float_parsing": "a number", "int_type": "a whole number",
    "int_parsing": "a whole number", "int_from_float": "a whole number", "string_type": "text",
    "bool_type": "true or false", "bool_parsing": "true or false", "model_type": "a mapping of keys",
    "dict_type": "a mapping of keys", "model_attributes_type": "a mapping of keys",
    "list_type": "a list", "tuple_type": "a list",
}
_COMPARE = {"greater_than": ("gt", ">"), "greater_than_equal": ("ge", ">="),
            "less_than": ("lt", "<"), "less_than_equal": ("le", "<=")}


def translate(err: dict, root: type[BaseModel]) -> list[tuple[FieldPath, FieldPath, str]]:
    """One pydantic error → [(field path, path whose mark to show, short message), ...].

    Usually one entry; a validator that raised :class:`FieldErrors` gives several.
    """
    exc = (err.get("ctx") or {}).get("error")
    if err["type"] == "value_error" and isinstance(exc, FieldErrors):
        loc = tuple(err["loc"])
        return [(loc + e.path, loc + e.path, e.message) for e in exc.errors]
    return [_translate_one(err, root)]


def _translate_one(err: dict, root: type[BaseModel]) -> tuple[FieldPath, FieldPath, str]:
    kind, loc, ctx = err["type"], tuple(err["loc"]), err.get("ctx") or {}
    got = show(err.get("input"))
    if kind == "missing":
        if loc and isinstance(loc[-1], int):
            return loc[:-1], loc[:-1], f"too few items (item [{loc[-1]}] is missing)"
        return loc, loc[:-1], "required key missing"
    if kind == "extra_forbidden":
        model = model_at(root, loc[:-1])
        allowed = list(model.model_fields) if model else []
        return loc, loc, "unknown key" + (f" ({did_you_mean(str(loc[-1]), allowed)})" if allowed else "")
    if kind in ("value_error", "assertion_error"):
        exc = ctx.get("error")
        if isinstance(exc, FieldError):
            path = loc + exc.path
            return path, path, exc.message
        text = str(exc) if exc is not None else err["msg"].removeprefix("Value error, ")
        return loc, loc, text
    if kind in _COMPARE:
        key, op = _COMPARE[kind]
        return loc, loc, f"must be {op} {_num(ctx.get(key))} (got {got})"
    if kind in _KIND:
        return loc, loc, f"must be {_KIND[kind]} (got {got})"
    if kind == "finite_number":
        return loc, loc, f"must be a finite number (got {got})"
    if kind == "literal_error":
        return loc, loc, f"must be one of {ctx.get('expected')} (got {got})"
    if kind in ("too_short", "too_long"):
        bound = "at least" if kind == "too_short" else "at most"
        n = ctx.get("min_length" if kind == "too_short" else "max_length")
        return loc, loc, f"must have {bound} {n} item{'s' if n != 1 else ''} (got {ctx.get('actual_length')})"
    if kind == "string_too_short":
        return loc, loc, "must not be empty"
    if kind == "string_pattern_mismatch":
        return loc, loc, f"must be a name of letters, digits, '_', '-' and '.' (got {got})"
    text = err["msg"].replace("Input should be", "must be")
    return loc, loc, f"{text[:1].lower()}{text[1:]} (got {got})"


def validation_messages(
    source: str, exc: ValidationError, root: type[BaseModel], marks: Marks, skip: Sequence[FieldPath] = ()
) -> list[tuple[Mark, str]]:
    """Every error of ``exc`` as (mark, one-line message).

    Parameters
    ----------
    source : str — the file path as the user gave it.
    root : the model that was validated (to list the allowed keys).
    skip : field paths whose values were dropped as structural problems:
        errors at or below them would only repeat the first report, and
        cross-field checks of a model that lost a field are unreliable, so
        both are left out.
    """
    skip = [tuple(s) for s in skip]
    errors = exc.errors()
    failed = [tuple(e["loc"]) for e in errors]
    out = []
    for err in errors:
        loc = tuple(err["loc"])
        if err["type"] == "value_error" and any(s[: len(loc)] == loc for s in skip):
            continue
        # A variable-length tuple counts only the items that validated: when an
        # item fails, pydantic also says the tuple is too short. Say it once.
        if err["type"] == "too_short" and any(len(f) > len(loc) and f[: len(loc)] == loc for f in failed):
            continue
        for path, anchor, what in translate(err, root):
            if any(path[: len(s)] == s for s in skip):
                continue
            mark = marks.at(anchor)
            out.append((mark, message(source, mark, path, what)))
    return out

"""Reading one file: its bytes within the limits, its text, its YAML with marks, its validation against a schema.

Every problem of a file is collected and raised at once as a
:class:`~cell.task.files.errors.CellInputError`, one line each,
``file:line:col: field.path: what is wrong``.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from typing import Generic, TypeVar

from pydantic import BaseModel, ValidationError

from cell.limits import MAX_YAML_BYTES

from .errors import CellInputError, capped, message, show, validation_messages
from .marked_yaml import Mark, Marks, Parsed, YamlSyntaxError, parse
from .schema import SCHEMAS

PathLike = str | os.PathLike
M = TypeVar("M", bound=BaseModel)

# The key only one kind of file has (as `cell validate` tells them apart).
IDENTIFYING_KEYS = {"part": "resting_poses", "layout": "arm", "job": "layout", "ranges": "ranges"}


@dataclass(frozen=True)
class Loaded(Generic[M]):
    """A validated file: its model, where it came from and where each key was written.

    Attributes
    ----------
    data : the validated pydantic model of the file.
    source : str — the path as the user gave it (used in messages).
    marks : line:col of every key, value and item, by field path.
    """

    data: M
    source: str
    marks: Marks = field(repr=False, compare=False)


def read_bytes(source: str, limit: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; CellInputError (one line) otherwise.

    A FIFO would block the open and a device (``/dev/zero``) never end, so
    only regular files are read, and never more than ``limit`` + 1 bytes.
    """
    raw = _read_bounded(source, limit)
    if len(raw) > limit:
        raise CellInputError(f"{source}: {what} too large (more than {_size(limit)}; the limit for cell files, "
                             f"see docs/input_limits.md)")
    return raw


def _read_bounded(source: str, limit: int) -> bytes:
    if not source:
        raise CellInputError("'': no file name given")
    if "\0" in source:
        raise CellInputError(f"{source!r}: a file name cannot hold a NUL character")
    try:
        st = os.stat(source)
        if stat.S_ISDIR(st.st_mode):
            raise CellInputError(f"{source}: is a folder, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise CellInputError(f"{source}: not a regular file (a device, pipe or socket)")
        if st.st_size > limit:
            raise CellInputError(f"{source}: file too large ({_size(st.st_size)}; at most {_size(limit)}, the limit "
                                 f"for cell files, see docs/input_limits.md)")
        with open(source, "rb") as f:
            return f.read(limit + 1)
    except FileNotFoundError:
        raise CellInputError(f"{source}: file not found") from None
    except OSError as e:  # permissions, symlink loops, names too long
        raise CellInputError(f"{source}: cannot read the file ({e.strerror or e})") from None


def _size(n: int) -> str:
    return f"{n / 1024 / 1024:.1f} MiB" if n >= 1024 * 1024 else (f"{n / 1024:.0f} KiB" if n >= 1024 else f"{n} bytes")


def _read_text(source: str) -> str:
    raw = read_bytes(source, MAX_YAML_BYTES)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw.count(b"\n", 0, e.start) + 1
        col = e.start - (raw.rfind(b"\n", 0, e.start) + 1) + 1
        raise CellInputError(f"{source}:{line}:{col}: not UTF-8 text (byte {raw[e.start]:#04x})") from None


def read_document(source: str) -> Parsed:
    """Read and parse one YAML file, within the limits; CellInputError (one line) if it cannot be."""
    text = _read_text(source)
    try:
        return parse(text)
    except YamlSyntaxError as e:
        raise CellInputError(message(source, e.mark, (), e.message)) from None


def load_file(path: PathLike, model: type[M]) -> Loaded[M]:
    """Read, parse and validate one YAML file against ``model``.

    Parameters
    ----------
    path : the file; messages name it as given.
    model : a :mod:`cell.task.files.schema` file model (PartFile, LayoutFile, ...).

    Raises
    ------
    CellInputError — with every problem of the file, sorted by position.
    """
    source = os.fspath(path)
    parsed = read_document(source)
    expected = ", ".join(model.model_fields)
    if parsed.data is None:
        raise CellInputError(message(source, Mark(1, 1), (), f"the file is empty (expected a mapping with keys: {expected})"))
    if not isinstance(parsed.data, dict):
        what = f"the top level must be a mapping of keys (got {show(parsed.data)}; expected keys: {expected})"
        raise CellInputError(message(source, parsed.marks.at(()), (), what))
    _right_kind(source, parsed, model)
    found = [(p.mark, message(source, p.mark, p.path, p.message)) for p in parsed.problems]
    data = None
    try:
        data = model.model_validate(parsed.data)
    except ValidationError as e:
        found += validation_messages(source, e, model, parsed.marks, skip=[p.path for p in parsed.problems if p.dropped])
    if found or data is None:
        found.sort(key=lambda item: item[0])
        raise CellInputError(capped(source, [line for _, line in found]))
    return Loaded(data, source, parsed.marks)


def _right_kind(source: str, parsed: Parsed, model: type[BaseModel]) -> None:
    """One line for a file of another kind (a job given as --cell), not a screen of unknown and missing keys."""
    kind = SCHEMAS.kind_of(model)
    if kind is None or IDENTIFYING_KEYS[kind] in parsed.data:
        return
    for other, key in IDENTIFYING_KEYS.items():
        if other != kind and key in parsed.data:
            where = (key,)
            raise CellInputError(message(source, parsed.marks.at(where), where, f"unknown key: this is a {other} file, "
                                         f"not a {kind} file (a {kind} file has {IDENTIFYING_KEYS[kind]}:)"))

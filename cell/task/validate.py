"""What ``cell validate`` does: check files of any kind, each as far as its kind's loader checks it.

The kind of a file is told by its folder (``parts/``, ``layouts/``,
``tasks/``, ``sweeps/``) or else by its keys (a part has ``resting_poses``, a
layout an ``arm``, a job a ``layout``, a sweep's ranges file ``ranges``).
Validating a job loads its layout and parts too, so their problems are
reported as well, each in its own file. This module sits above the three
layers: it needs the loader of every kind. The JSON Schema of the files is
:func:`cell.task.files.schema.json_schema`.
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path

from .files.errors import CellInputError
from .files.read import IDENTIFYING_KEYS, read_document
from .files.schema import SCHEMAS

KINDS = tuple(SCHEMAS)  # part, layout, job, ranges
_FOLDERS = {"parts": "part", "layouts": "layout", "tasks": "job", "sweeps": "ranges"}


def file_kind(path: str) -> str | None:
    """part, layout, job or ranges — by the file's folder, else by its top-level keys; None if neither tells.

    Raises CellInputError when the folder does not tell and the file cannot be read or parsed.
    """
    folder = Path(os.path.abspath(path)).parent.name  # abspath: no symlinks followed (a loop must not raise here)
    if folder in _FOLDERS:
        return _FOLDERS[folder]
    data = read_document(path).data
    if isinstance(data, dict):
        for kind, key in IDENTIFYING_KEYS.items():  # the key only that kind of file has
            if key in data:
                return kind
    return None


def check(path: str, kind: str | None = None) -> tuple[str | None, list[str]]:
    """Validate one file: (its kind, every problem as a one-line message); no problems → an empty list."""
    if kind is None:
        try:  # a file that cannot be read or parsed says so, whatever its kind
            kind = file_kind(path)
        except CellInputError as e:
            return None, list(e.errors)
    if kind is None:
        return None, [f"{path}: cannot tell what kind of file this is (a part file has resting_poses, a layout an arm, "
                      f"a job a layout); put it in parts/, layouts/ or tasks/, or give --kind"]
    module, name = {"part": (".files.load", "load_part"), "layout": (".geometry.layout_checks", "load_layout"),
                     "job": (".compile.job", "load_job"), "ranges": (".files.load", "load_ranges")}[kind]
    loader = getattr(importlib.import_module(module, __package__), name)  # a part file needs no layout or job checks
    try:
        loader(path)
    except CellInputError as e:
        return kind, list(e.errors)
    return kind, []

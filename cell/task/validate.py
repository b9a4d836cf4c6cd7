"""What ``cell validate`` and ``cell schema`` do: check files of any kind; export the JSON Schema.

The kind of a file is told by its folder (``parts/``, ``layouts/``,
``tasks/``, ``sweeps/``) or else by its keys (a part has ``resting_poses``, a
layout an ``arm``, a job a ``layout``, a sweep's ranges file ``ranges``). Validating a job loads its layout and parts
too, so their problems are reported as well, each in its own file.
"""

from __future__ import annotations

import os
from pathlib import Path

from pydantic.json_schema import models_json_schema

from .files.errors import CellInputError
from .files.schema import SCHEMAS

KINDS = (*SCHEMAS, "ranges")  # part, layout, job; and the ranges file of `cell sweep`
_FOLDERS = {"parts": "part", "layouts": "layout", "tasks": "job", "sweeps": "ranges"}


def _schemas() -> dict:
    """Every kind's file model (the ranges file's lives with the sweep, which builds on this layer)."""
    from cell.task.files.schema_ranges import RangesFile

    return {**SCHEMAS, "ranges": RangesFile}


def file_kind(path: str) -> str | None:
    """part, layout or job — by the file's folder, else by its top-level keys; None if neither tells.

    Raises CellInputError when the folder does not tell and the file cannot be read or parsed.
    """
    from .files.load import IDENTIFYING_KEYS, read_document

    folder = Path(os.path.abspath(path)).parent.name  # abspath: no symlinks followed (a loop must not raise here)
    if folder in _FOLDERS:
        return _FOLDERS[folder]
    data = read_document(path).data
    if isinstance(data, dict):
        for kind, key in {**IDENTIFYING_KEYS, "ranges": "ranges"}.items():  # the key only that kind of file has
            if key in data:
                return kind
    return None


def check(path: str, kind: str | None = None) -> tuple[str | None, list[str]]:
    """Validate one file: (its kind, every problem as a one-line message); no problems → an empty list."""
    from cell.task.files.schema_ranges import load_ranges

    from .compile.job import load_job
    from .files.load import load_layout, load_part

    if kind is None:
        try:  # a file that cannot be read or parsed says so, whatever its kind
            kind = file_kind(path)
        except CellInputError as e:
            return None, list(e.errors)
    if kind is None:
        return None, [f"{path}: cannot tell what kind of file this is (a part file has resting_poses, a layout an arm, "
                      f"a job a layout); put it in parts/, layouts/ or tasks/, or give --kind"]
    loader = {"part": load_part, "layout": load_layout, "job": load_job, "ranges": load_ranges}[kind]
    try:
        loader(path)
    except CellInputError as e:
        return kind, list(e.errors)
    return kind, []


def json_schema(kind: str | None = None) -> dict:
    """The JSON Schema (draft 2020-12) of one kind of file, or of any of them (``anyOf``)."""
    if kind is not None:
        schema = _schemas()[kind].model_json_schema()
        schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
        return schema
    models = _schemas()
    _, defs = models_json_schema([(model, "validation") for model in models.values()], ref_template="#/$defs/{model}")
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "cell files: a part, a layout, a job or a sweep's ranges",
        "anyOf": [{"$ref": f"#/$defs/{model.__name__}"} for model in models.values()],
        "$defs": defs["$defs"],
    }

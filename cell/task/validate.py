"""What ``cell validate`` and ``cell schema`` do: check files of any kind; export the JSON Schema.

The kind of a file is told by its folder (``parts/``, ``layouts/``,
``tasks/``) or else by its keys (a part has ``resting_poses``, a layout an
``arm``, a job a ``layout``). Validating a job loads its layout and parts
too, so their problems are reported as well, each in its own file.
"""

from __future__ import annotations

import os
from pathlib import Path

from pydantic.json_schema import models_json_schema

from .errors import CellInputError
from .marked_yaml import YamlSyntaxError, parse
from .schema import SCHEMAS

KINDS = tuple(SCHEMAS)  # part, layout, job
_FOLDERS = {"parts": "part", "layouts": "layout", "tasks": "job"}
_KEYS = (("resting_poses", "part"), ("arm", "layout"), ("layout", "job"))


def file_kind(path: str) -> str | None:
    """part, layout or job — by the file's folder, else by its top-level keys; None if neither tells."""
    folder = Path(path).resolve().parent.name
    if folder in _FOLDERS:
        return _FOLDERS[folder]
    try:
        data = parse(Path(path).read_text(encoding="utf-8-sig")).data
    except (OSError, UnicodeDecodeError, YamlSyntaxError):
        return None
    if isinstance(data, dict):
        for key, kind in _KEYS:
            if key in data:
                return kind
    return None


def check(path: str, kind: str | None = None) -> tuple[str | None, list[str]]:
    """Validate one file: (its kind, every problem as a one-line message); no problems → an empty list."""
    from .job import load_job
    from .load import load_file, load_layout, load_part

    kind = kind or file_kind(path)
    if kind is None:
        try:  # a file that cannot be read or parsed says so, whatever its kind
            load_file(path, SCHEMAS["part"])
        except CellInputError as e:
            if not os.path.isfile(path) or "YAML syntax error" in str(e) or "not UTF-8" in str(e):
                return None, list(e.errors)
        return None, [f"{path}: cannot tell what kind of file this is (a part file has resting_poses, a layout an arm, "
                      f"a job a layout); put it in parts/, layouts/ or tasks/, or give --kind"]
    loader = {"part": load_part, "layout": load_layout, "job": load_job}[kind]
    try:
        loader(path)
    except CellInputError as e:
        return kind, list(e.errors)
    return kind, []


def json_schema(kind: str | None = None) -> dict:
    """The JSON Schema (draft 2020-12) of one kind of file, or of any of them (``anyOf``)."""
    if kind is not None:
        schema = SCHEMAS[kind].model_json_schema()
        schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
        return schema
    _, defs = models_json_schema([(model, "validation") for model in SCHEMAS.values()], ref_template="#/$defs/{model}")
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "cell files: a part, a layout or a job",
        "anyOf": [{"$ref": f"#/$defs/{model.__name__}"} for model in SCHEMAS.values()],
        "$defs": defs["$defs"],
    }

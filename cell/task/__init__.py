"""The task front end: YAML files → validated, immutable specs → SI models.

``schema`` holds the pydantic models of the files (the one source of the
validator and of the exported JSON Schema); ``load`` reads files, reports
every problem at once as ``file:line:col: field.path: what is wrong`` and
converts specs to the nominal model (``arm_model``, ``throw_model``).
"""

from .errors import CellInputError
from .load import (
    DEFAULT_LAYOUT,
    DEFAULT_PART,
    LayoutSpec,
    Loaded,
    PartSpec,
    R_AP,
    arm_model,
    load_file,
    load_layout,
    load_part,
    throw_model,
)
from .schema import SCHEMAS, LayoutFile, PartFile

__all__ = [
    "CellInputError",
    "DEFAULT_LAYOUT",
    "DEFAULT_PART",
    "LayoutSpec",
    "Loaded",
    "PartSpec",
    "R_AP",
    "arm_model",
    "load_file",
    "load_layout",
    "load_part",
    "throw_model",
    "SCHEMAS",
    "LayoutFile",
    "PartFile",
]

"""The task front end: YAML files → validated, immutable specs → SI models.

``schema`` holds the pydantic models of the files (the one source of the
validator and of the exported JSON Schema); ``load`` reads files, reports
every problem at once as ``file:line:col: field.path: what is wrong`` and
converts specs to the nominal model (``arm_model``, ``throw_model``);
``job.load_job`` loads a job with its layout and parts; ``compile.compile_job``
turns it into ordered throw goals (ẏ windows, plans, certified clearances).
"""

from .files.errors import CellInputError
from .files.load import (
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
from .files.schema import SCHEMAS, LayoutFile, PartFile
from .files.schema_job import JobFile


def __getattr__(name: str):
    # the compiler pulls in the planners: loaded on first use, so that reading files stays light
    if name in ("compile_job", "CompiledJob", "ThrowGoal", "CompileOptions"):
        from .compile import compiler as _compile

        return getattr(_compile, name)
    if name in ("load_job", "JobSpec"):
        from .compile import job as _job

        return getattr(_job, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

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
    "JobFile",
    "load_job",
    "JobSpec",
    "compile_job",
    "CompiledJob",
    "ThrowGoal",
    "CompileOptions",
]

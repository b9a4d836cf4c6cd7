"""The task front end: YAML files → checked specs → throw goals, in three layers that import only downwards.

- :mod:`.files` — a file as a validated, immutable spec: marked YAML, the
  schemas (part, layout, job, a sweep's ranges), ``file:line:col`` errors,
  paths inside the project, meshes, and the nominal model in SI;
- :mod:`.geometry` — the cell in the throwing plane: planar poses, a part's
  convex pieces, the scene, certified flight clearance, the braked arm, and
  the layout's geometric rules (:func:`load_layout` is a layout read and
  checked);
- :mod:`.compile` — a job with every reference checked (:func:`load_job`) and
  its compile into ordered throw goals (ẏ rules, assignment, plans, clearances).

Everything here is loaded on first use (``from cell.task import load_job``):
reading a file never pulls in the planners.
"""

from __future__ import annotations

import importlib

_HOMES = {
    "CellInputError": ".files.errors",
    "DEFAULT_LAYOUT": ".files.load", "DEFAULT_PART": ".files.load", "LayoutSpec": ".files.specs",
    "PartSpec": ".files.specs", "load_part": ".files.load", "read_layout": ".files.load", "load_ranges": ".files.load",
    "Loaded": ".files.read", "load_file": ".files.read",
    "R_AP": ".files.axes",
    "arm_model": ".files.nominal", "throw_model": ".files.nominal",
    "SCHEMAS": ".files.schema", "LayoutFile": ".files.schema", "PartFile": ".files.schema", "json_schema": ".files.schema",
    "JobFile": ".files.schema_job",
    "load_layout": ".geometry.layout_checks",
    "load_job": ".compile.job", "JobSpec": ".compile.job",
    "compile_job": ".compile.compiler", "CompiledJob": ".compile.compiler", "ThrowGoal": ".compile.compiler",
    "CompileOptions": ".compile.compiler",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(_HOMES[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""The package contract: which part of `cell` may import which, read from the code itself (its ``ast``).

Every import counts, those inside functions too (a lazy import is still an
arrow). The arrows allowed are :data:`ALLOWED`; the modules must form no
cycle; pybullet only in ``cell.sim``, mcap only in ``cell.log``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

CELL = Path(__file__).resolve().parents[1] / "cell"

UTILITIES = {"cell.limits", "cell.blas", "cell.json_numbers", "cell.signals", "cell.output_files", "cell.terminal"}  # leaves: they import nothing of cell
TASK = {"cell.task.files", "cell.task.geometry", "cell.task.compile", "cell.task"}

# unit → the units it may import (besides itself). A unit is a top-level package of cell, one of cell.task's three
# layers, or cell.task's own top (its __init__ and validate, which sit above the layers).
ALLOWED: dict[str, set[str]] = {
    "cell.model": set(),
    "cell.plan": {"cell.model"},
    "cell.task.files": {"cell.model"},
    "cell.task.geometry": {"cell.task.files", "cell.model"},
    "cell.task.compile": {"cell.task.files", "cell.task.geometry", "cell.plan", "cell.model"},
    "cell.task": {"cell.task.files", "cell.task.geometry", "cell.task.compile"},
    "cell.learn": {"cell.plan", "cell.model"},
    "cell.sim": {"cell.task.files", "cell.model"},  # the plant's settings are built from the specs
    "cell.log": set(),
    "cell.run": {"cell.learn", "cell.sim", "cell.log", *TASK, "cell.plan", "cell.model"},
    "cell.sweep": {"cell.run", "cell.learn", "cell.sim", *TASK, "cell.plan", "cell.model"},
    "cell.commands": {"cell.sweep", "cell.run", "cell.learn", "cell.sim", "cell.log", *TASK, "cell.plan", "cell.model"},
    "cell.cli": {"cell.commands", "cell.task.files"},
    "cell.__main__": {"cell.cli"},
    "cell": set(),
}
ALLOWED = {unit: allowed | UTILITIES for unit, allowed in ALLOWED.items()}
ALLOWED.update({u: set() for u in UTILITIES})
EXTERNAL = {"pybullet": {"cell.sim"}, "mcap": {"cell.log"}, "mcap_protobuf": {"cell.log"}}


def _module(path: Path) -> str:
    parts = path.relative_to(CELL.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module(p): p for p in sorted(CELL.rglob("*.py"))}


def _package(module: str) -> str:
    return module if MODULES[module].name == "__init__.py" else module.rsplit(".", 1)[0]


def imports(module: str) -> set[str]:
    """Every module of cell that ``module`` imports (resolved: ``from a import b`` is a.b when that is a module),
    and the names of the outside packages it imports."""
    out = set()
    for node in ast.walk(ast.parse(MODULES[module].read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _package(module).split(".")[: len(_package(module).split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            out |= {f"{target}.{a.name}" if f"{target}.{a.name}" in MODULES else target for a in node.names}
    return out


def unit(module: str) -> str:
    """The part of cell a module belongs to (see :data:`ALLOWED`)."""
    for layer in ("cell.task.files", "cell.task.geometry", "cell.task.compile"):
        if module == layer or module.startswith(layer + "."):
            return layer
    if module.startswith("cell.task"):
        return "cell.task"
    return ".".join(module.split(".")[:2])


GRAPH = {m: {i for i in imports(m) if i in MODULES} for m in MODULES}


@pytest.mark.parametrize("module", sorted(MODULES))
def test_every_import_is_an_allowed_arrow(module):
    wrong = sorted(i for i in GRAPH[module] if unit(i) != unit(module) and unit(i) not in ALLOWED[unit(module)])
    assert not wrong, f"{module} ({unit(module)}) may not import {wrong}"


def test_the_rules_the_issue_names_hold():
    def reaches(src_unit: str) -> set[str]:
        return {unit(i) for m in MODULES if unit(m) == src_unit for i in GRAPH[m]}

    for layer in TASK:
        assert not reaches(layer) & {"cell.sim", "cell.sweep", "cell.run", "cell.learn", "cell.log"}, layer
    assert "cell.sim" not in reaches("cell.learn")
    assert not reaches("cell.sim") & {"cell.plan", "cell.learn"}
    assert reaches("cell.model") <= {"cell.model"}


def test_no_import_cycle():
    """No module reaches itself through the imports of cell (a package's own ``__init__`` importing its modules
    is no cycle: the package is already being imported when they import it)."""
    def arrows(m):  # an import also runs the packages above the module imported, but not m's own
        out = set()
        for i in GRAPH[m]:
            parts = i.split(".")
            out |= {".".join(parts[:k]) for k in range(2, len(parts) + 1)} & set(MODULES)
        return {i for i in out if not m.startswith(i + ".")} - {m}

    edges = {m: arrows(m) for m in MODULES}
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for m in sorted(MODULES):
        if m not in index:
            visit(m)
    assert not cycles, cycles


def test_pybullet_and_mcap_stay_in_their_packages():
    for module in MODULES:
        for name in imports(module):
            top = name.split(".")[0]
            if top in EXTERNAL:
                assert unit(module) in EXTERNAL[top], f"{module} imports {name}"


def test_the_commands_know_every_kind_of_file_without_importing_the_schemas():
    from cell.commands.common import FILE_KINDS
    from cell.task.validate import KINDS

    assert FILE_KINDS == KINDS

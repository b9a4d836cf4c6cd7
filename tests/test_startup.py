"""Commands that start at once: each imports what it uses and nothing else (issue 14, item 4).

Asserted on the modules a fresh process holds after the command has run, not on a time.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from cell.run import RunOptions, run_job
from tests.conftest import PAPER_JOB, ROOT

pytestmark = pytest.mark.slow  # a process per command, and a run for the log

HEAVY = ("cvxpy", "dask", "distributed", "pybullet", "matplotlib")

_SNIPPET = """
import json, sys
from cell.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as e:
    code = e.code
print(json.dumps({"code": code, "modules": sorted(sys.modules)}), file=sys.__stderr__)
"""


def modules_after(*argv, full: bool = False) -> tuple[int, set[str]]:
    """The exit code of ``cell *argv`` in a fresh interpreter, and every package it imported (``full``: every
    module, by its dotted name)."""
    done = subprocess.run([sys.executable, "-c", _SNIPPET, *map(str, argv)], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)
    last = json.loads(done.stderr.strip().splitlines()[-1])
    return last["code"], set(last["modules"]) if full else {m.split(".")[0] for m in last["modules"]}


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    out = tmp_path_factory.mktemp("startup") / "paper.mcap"
    run_job(PAPER_JOB, out, RunOptions(images=False))
    return out


@pytest.mark.parametrize("argv", [("--help",), ("validate", "parts/block.yaml"), ("validate", "tasks/sort_three.yaml"),
                                  ("schema", "part"), ("inspect", "LOG")])
def test_commands_that_read_files_import_no_solver_simulator_or_plotter(argv, log):
    argv = [str(log) if a == "LOG" else a for a in argv]
    code, modules = modules_after(*argv)
    assert code == 0
    assert not modules & set(HEAVY), f"cell {' '.join(argv)} imported {sorted(modules & set(HEAVY))}"


def test_help_imports_no_numpy():
    code, modules = modules_after("--help")
    assert code == 0 and not modules & {"numpy", "pydantic", "yaml"}, sorted(modules & {"numpy", "pydantic", "yaml"})


def test_a_command_imports_its_own_module_and_no_other_commands():
    code, modules = modules_after("validate", "parts/block.yaml", full=True)
    commands = {m for m in modules if m.startswith("cell.commands.")}
    assert code == 0 and commands == {"cell.commands.validate", "cell.commands.common"}, sorted(commands)


def test_validating_a_part_builds_no_layout_model():
    code, modules = modules_after("validate", "parts/block.yaml", full=True)
    layout_models = {f"cell.task.files.{m}" for m in ("schema_layout", "schema_cell", "schema_plant")}
    assert code == 0 and "cell.task.files.schema" in modules
    assert not modules & layout_models, sorted(modules & layout_models)


def test_plan_imports_the_planner_but_no_cvxpy_for_a_monotone_goal():
    code, modules = modules_after("plan", "--goal", "0", "0.4", "150", "0", "--json")
    assert code == 0
    assert {"clarabel"} <= modules  # what it does use
    assert not modules & set(HEAVY), sorted(modules & set(HEAVY))


@pytest.mark.parametrize("argv", [("validate", "parts/block.yaml"), ("validate", "layouts/paper_cell.yaml"),
                                  ("plan", "--goal", "0", "0.4", "150", "0", "--json")])
def test_a_mesh_read_before_is_read_from_the_mesh_cache_without_trimesh(argv):
    first_code, first = modules_after(*argv)  # a fresh cache (the test's own): parsed, and the entry written
    code, modules = modules_after(*argv, full=True)
    assert first_code == code == 0 and "trimesh" in first
    assert "trimesh" not in modules, f"cell {' '.join(argv)} imported trimesh with its mesh cache warm"
    # nor what trimesh would have brought: the planner's SLSQP, Brent searches and LP matrices are scipy's
    # algorithms without scipy.optimize or scipy.sparse (tests/test_scipy_ports.py)
    assert not modules & {"scipy.optimize", "scipy.sparse", "scipy.spatial"}, sorted(m for m in modules if "scipy." in m)
    # nor importlib.metadata (~20 ms: email, zipfile, csv), which pydantic's plugin loader imports to look for
    # plugins that cell turns off (cell.cli._no_pydantic_plugin_loader)
    assert "importlib.metadata" not in modules, f"cell {' '.join(argv)} imported importlib.metadata"
    # nor numpy.ma (~12 ms), which np.unique imports in numpy 2 (cell.plan.nlp.distinct_sorted)
    assert "numpy.ma" not in modules, f"cell {' '.join(argv)} imported numpy.ma"


def test_the_stand_in_pydantic_plugin_loader_hands_anything_else_to_pydantics_own():
    """cell.cli's loader with every plugin off answers get_plugins; a pydantic that asks its loader for any other
    name (a later version) gets pydantic's own module's, never an ImportError that would stop every command."""
    code = ("import os, sys\n"
            "os.environ['PYDANTIC_DISABLE_PLUGINS'] = '__all__'\n"
            "from cell.cli import _no_pydantic_plugin_loader\n"
            "_no_pydantic_plugin_loader()\n"
            "from pydantic.plugin._loader import get_plugins\n"
            "assert tuple(get_plugins()) == () and 'importlib.metadata' not in sys.modules\n"
            "import pydantic\n"
            "class M(pydantic.BaseModel):\n"
            "    x: int\n"
            "assert M(x=1).x == 1\n"
            "from pydantic.plugin._loader import _loading_plugins, entry_points\n"
            "assert _loading_plugins is False and callable(entry_points)\n"
            "assert sys.modules['pydantic.plugin._loader'].__file__.endswith('_loader.py')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr

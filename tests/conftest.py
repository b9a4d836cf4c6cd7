"""What every test file shares: the repository, the paper's goal and cell, and two ways to run ``cell``.

Fakes with known answers (a planner, a thrower) are in ``fakes.py``. Tests
marked ``slow`` (a few seconds or more each) are left out of the edit loop's
fast lane: ``pytest -m "not slow"``; the CI runs them all.
"""

from __future__ import annotations

import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from cell.cli import main
from cell.model import ArmModel, RestingGeometry, ThrowModel, TorqueSpeedCurve

ROOT = Path(__file__).resolve().parents[1]  # the repository: parts/, layouts/, tasks/
PAPER_GOAL = np.array([0.0, 0.4, np.radians(150.0), 0.0])
PAPER_JOB = ROOT / "tasks" / "paper_throw.yaml"


def hand_model(plate_thickness=0.004, viscous=0.05) -> ThrowModel:
    """The paper's cell typed by hand (independent of the YAML loader)."""
    m_arm, L, t = 2700 * 0.62 * 0.15 * 0.006, 0.62, 0.006
    arm = ArmModel(
        inertia=m_arm * (L**2 + t**2) / 12 + m_arm * (t / 2) ** 2,
        first_moment_u=0.0,
        first_moment_v=-m_arm * t / 2,
        theta_min=-np.pi / 2,
        theta_max=np.pi / 2,
        theta_dot_max=4 * np.pi,
        torque_curve=TorqueSpeedCurve((0.0, 4 * np.pi), (18.0, 0.7 * 18.0)),
        viscous_friction=viscous,
        radius_min=0.10,
        radius_max=0.30,
        plate_thickness=plate_thickness,
        stopper_height=0.002,
    )
    m = 0.029
    part = RestingGeometry(mass=m, inertia=m * (0.06**2 + 0.03**2) / 12, height=0.015, l_A=0.03, l_B=0.03)
    return ThrowModel(part, arm, gravity=9.81)


@pytest.fixture
def model() -> ThrowModel:
    return hand_model()


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    """Exit code, stdout and stderr of ``cell *argv`` in this process, whether main returns or exits."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def cell_process(*argv, cwd=ROOT, script: bool = False) -> subprocess.CompletedProcess:
    """``cell *argv`` in a process of its own, text captured: ``python -m cell``, or the installed console
    script (``script``). The timeout only keeps a hung process from hanging the suite: far beyond any run here,
    also on a busy machine."""
    command = [str(console_script())] if script else [sys.executable, "-m", "cell"]
    return subprocess.run([*command, *map(str, argv)], capture_output=True, text=True, encoding="utf-8", cwd=cwd,
                          timeout=1800)


def console_script() -> Path:
    """The ``cell`` command pip installed beside this Python; a test that needs it fails (never skips) without it."""
    path = Path(sysconfig.get_path("scripts")) / ("cell.exe" if sys.platform == "win32" else "cell")
    assert path.is_file(), f"the console script is not installed at {path} (pip install -e .)"
    return path


@dataclass(frozen=True)
class PaperCell:
    """The shipped paper cell as the loader reads it: layout, block, nominal model, plant spec and plant body."""

    layout: object
    part: object
    model: ThrowModel
    spec: object
    body: object


@pytest.fixture(scope="session")
def paper_cell() -> PaperCell:
    from cell.sim.settings import part_body, plant_spec
    from cell.task import load_layout, load_part, throw_model

    layout, part = load_layout(), load_part()
    return PaperCell(layout, part, throw_model(layout, part), plant_spec(layout), part_body(part))


@pytest.fixture(scope="session")
def paper_plan(paper_cell):
    """The convex planner's plan of the paper's goal in the shipped cell."""
    from cell.plan import plan

    result = plan(paper_cell.model, PAPER_GOAL)
    assert result.feasible
    return result


@pytest.fixture(scope="session")
def paper_trial(paper_cell, paper_plan):
    """The paper's throw on the default plant, simulated once per test run: (the plan, its ground-truth record)."""
    from cell.run.sim_thrower import command_from_plan
    from cell.sim.plant import Plant

    with Plant(paper_cell.spec, paper_cell.body) as plant:
        record = plant.throw(command_from_plan(paper_plan, paper_cell.model, paper_plan.release.flight_time + 0.005))
    return paper_plan, record


@pytest.fixture(scope="session", autouse=True)
def session_compile_cache(tmp_path_factory):
    """A compile cache for what module and session fixtures compile (set up before them, unlike the one below), so
    that no fixture reads or writes the repository's ``.cell-cache/``: a run served from entries an earlier session
    left there would differ from a fresh one in the last bits (see :mod:`cell.task.compile.cache`)."""
    patch = pytest.MonkeyPatch()
    patch.setenv("CELL_CACHE_DIR", str(tmp_path_factory.mktemp("cell-cache-session")))
    yield
    patch.undo()


@pytest.fixture(scope="module", autouse=True)
def module_compile_cache(tmp_path_factory, session_compile_cache):
    """Each test module's fixtures compile through a cache of the module's own, empty at its start: a module fixture
    never reuses goal entries another module's fixtures wrote (the same nest aimed at by two jobs), which would agree
    with a fresh compile only to ~1e-9, not bit for bit."""
    patch = pytest.MonkeyPatch()
    patch.setenv("CELL_CACHE_DIR", str(tmp_path_factory.mktemp("cell-cache-module")))
    yield
    patch.undo()


@pytest.fixture(autouse=True)
def own_compile_cache(tmp_path_factory, monkeypatch):
    """Every test compiles through a compile cache of its own, empty at its start (``cell compile`` and ``cell run``
    use one by default), outside its ``tmp_path``: no test sees another's entries, none writes into the
    repository's ``.cell-cache/``."""
    monkeypatch.setenv("CELL_CACHE_DIR", str(tmp_path_factory.mktemp("cell-cache")))

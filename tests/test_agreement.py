"""The certified optimum did not move: plans, ẏ windows and compiles agree with the record of the base code.

The record ``tests/data/base_agreement.json`` was made by the code before issue 14 (the batched clearance,
the direct Clarabel programs, the faster flight inverse), from a worktree of the base commit::

    ../i14-base/.venv/bin/python tools/record_agreement.py --goals > tests/data/base_agreement.json

(``tools/record_agreement.py`` says more). It holds the benchmark goals of ``tools/bench_plan.py`` (the
paper's first), the convex plan and the phase-plane optimum of each, the ẏ windows at each goal's (x, y, φ),
and ``cell compile --json`` of every ``tasks/*.yaml``. Tolerances (issue 14): objective 1e-6, ẏ 1e-4 m/s;
certified distances 1e-6 m.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import agreement  # noqa: E402

RECORD = json.loads(agreement.RECORD.read_text())


@pytest.fixture(scope="module")
def default_model():
    return agreement.default_model()


def test_plans_of_the_benchmark_goals_agree(default_model):
    worst = agreement.compare_plans(RECORD, default_model)
    assert worst["status"] == 0
    assert worst["plan objective"] <= agreement.OBJECTIVE_TOL
    assert worst["phase-plane optimum"] <= agreement.OBJECTIVE_TOL
    assert worst["certificate"] <= agreement.OBJECTIVE_TOL


def test_ydot_windows_of_the_benchmark_goals_agree(default_model):
    # every third goal, the paper's first (all 20 take ~40 s: ``python tools/agreement.py --windows`` checks them all)
    worst = agreement.compare_windows({"windows": RECORD["windows"][::3]}, default_model)
    assert worst["ẏ window"] <= agreement.YDOT_TOL
    assert worst["grid margin"] <= agreement.OBJECTIVE_TOL


def test_compiles_of_the_shipped_jobs_agree():
    worst = agreement.compare_jobs(RECORD)
    assert worst["names"] == 0
    for key in ("ẏ chosen", "ẏ window", "arm ẏ window"):
        assert worst[key] <= agreement.YDOT_TOL, key
    assert worst["margin"] <= agreement.OBJECTIVE_TOL
    assert worst["clearance"] <= agreement.CLEARANCE_TOL
    assert worst["release"] <= 1e-6

"""`cell throw` as a user runs it: the JSON contract, exit codes, one-line errors for bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from cell.cli import main
from cell.task import DEFAULT_LAYOUT, DEFAULT_PART
from conftest import run_cli as run

ERROR_KEYS = {"position_mm", "phi_deg", "ydot_mps"}
Z_KEYS = {"x", "y", "phi", "ydot"}


@pytest.fixture(scope="module")
def paper_run():
    """`cell throw --goal 0 0.4 150 0 --json` on the paper's cell (run once for several checks)."""
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["throw", "--goal", "0", "0.4", "150", "0", "--json"])
    return code, out.getvalue(), err.getvalue()


def test_paper_goal_learns_to_tolerance(paper_run):
    code, out, err = paper_run
    assert code == 0, err
    result = json.loads(out)  # exactly one JSON object
    assert result["converged"] is True
    assert 2 <= result["trials_to_tolerance"] <= 5
    trials = result["trials"]
    first = trials[0]["error_true"]
    assert first["position_mm"] >= 5 or first["phi_deg"] >= 0.5  # the plant really differs from the model
    k = result["trials_to_tolerance"]
    for t in trials[k - 1:]:  # on target from there on, by the truth too
        e = t["error_true"]
        assert e["position_mm"] < 2.5 and e["phi_deg"] < 0.1 and e["ydot_mps"] < 0.01


def test_json_contract(paper_run):
    _, out, _ = paper_run
    result = json.loads(out)
    assert {"converged", "trials_to_tolerance", "trials", "plant"} <= set(result)
    for i, t in enumerate(result["trials"], start=1):
        assert t["trial"] == i
        assert set(t["virtual_goal"]) == Z_KEYS and set(t["measured"]) == Z_KEYS and set(t["true"]) == Z_KEYS
        assert set(t["error_true"]) == ERROR_KEYS and set(t["error_measured"]) == ERROR_KEYS
        assert t["grasp"] in {"held", "slipped", "rolled_A", "rolled_B", "lifted"}
        assert t["plan_status"] == "optimal"
    assert result["trials"][0]["virtual_goal"] == {"x": 0.0, "y": 0.4, "phi": pytest.approx(math.radians(150)), "ydot": 0.0}
    plant = result["plant"]  # the mismatch in force, SI
    assert plant["tracking"]["kp_Nm_per_rad"] > 0 and plant["joint_friction"]["coulomb_Nm"] > 0
    assert plant["part_error"]["inertia_factor"] != 1 and plant["camera"]["noise_m"] > 0


def test_one_trial_is_not_enough(capsys):
    code, out, _ = run(capsys, "throw", "--goal", "0", "0.4", "150", "0", "--trials", "1", "--json")
    assert code == 1
    result = json.loads(out)
    assert result["converged"] is False and result["trials_to_tolerance"] is None and len(result["trials"]) == 1


def test_summary_is_a_table(capsys):
    code, out, _ = run(capsys, "throw", "--goal", "0", "0.4", "150", "0", "--trials", "2")
    assert code == 1  # on target at trial 2 but not yet confirmed
    assert "true error" in out and "NOT on target" in out and out.count("\n") == 4


def test_unreachable_goal_exits_1_with_the_reason(capsys):
    code, out, _ = run(capsys, "throw", "--goal", "2", "0", "120", "-4", "--json")
    assert code == 1
    result = json.loads(out)
    assert result["trials"][0]["plan_status"] == "infeasible" and "cannot plan the goal" in result["reason"]


def test_malformed_number_is_one_line_exit_2(capsys):
    code, out, err = run(capsys, "throw", "--goal", "0", "0.4", "abc", "0")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "not a number: 'abc'" in err and "Traceback" not in err


def _layout_with(tmp_path: Path, plant_text: str) -> str:
    text = DEFAULT_LAYOUT.read_text()
    text = text[: text.index("plant:")] + plant_text
    path = tmp_path / "cell.yaml"
    path.write_text(text)
    return str(path)


def test_bad_plant_section_points_at_the_line(capsys, tmp_path):
    layout = _layout_with(tmp_path, "plant:\n  tracking: {kp_Nm_per_rad: -1}\n")
    code, _, err = run(capsys, "throw", "--goal", "0", "0.4", "150", "0", "--cell", layout, "--part", str(DEFAULT_PART))
    assert code == 2
    line = err.strip()
    assert "\n" not in line and line.startswith(f"{layout}:")
    assert "plant.tracking.kp_Nm_per_rad: must be > 0 (got -1)" in line


def test_camera_must_run_on_the_plant_clock(capsys, tmp_path):
    layout = _layout_with(tmp_path, "plant:\n  time_step_ms: 0.3\n")
    code, _, err = run(capsys, "throw", "--goal", "0", "0.4", "150", "0", "--cell", layout)
    assert code == 2 and "plant.camera.rate_hz: the frame period must be a whole number of time steps" in err
    layout = _layout_with(tmp_path, "plant:\n  time_step_ms: 4.1667\n")
    code, _, err = run(capsys, "throw", "--goal", "0", "0.4", "150", "0", "--cell", layout)
    assert code == 2 and "plant.time_step_ms: must be <= 0.5" in err


def test_tolerance_is_configurable(capsys):
    code, out, _ = run(capsys, "throw", "--goal", "0", "0.4", "150", "0", "--tolerance", "20", "2", "0.1", "--json")
    assert code == 0
    result = json.loads(out)
    assert result["trials_to_tolerance"] == 1 and result["tolerance"] == {"position_mm": 20, "phi_deg": pytest.approx(2), "ydot_mps": 0.1}
    code, _, err = run(capsys, "throw", "--goal", "0", "0.4", "150", "0", "--tolerance", "0", "2", "0.1")
    assert code == 2 and "must be > 0" in err

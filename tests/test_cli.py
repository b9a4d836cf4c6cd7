"""`cell plan` as a user runs it: JSON contract, exit codes, one-line errors."""

import json

import numpy as np
import pytest

from conftest import cell_process, run_cli as run
from cell.model import flight_map, wrap_angle


def test_paper_goal_json(capsys):
    code, out, err = run(capsys, "plan", "--goal", "0", "0.4", "150", "0", "--json")
    assert code == 0, err
    plan = json.loads(out)  # exactly one JSON object
    assert plan["status"] == "optimal" and plan["feasible"] is True and plan["reason"] is None
    assert plan["method"] == "convex" and plan["objective_name"] == "maxmin"
    assert plan["certificate"]["gap"] < 1e-3 and plan["certificate"]["upper_bound"] > 0
    search = plan["start_search"]
    assert len(search["theta"]) == len(search["objective"]) >= 7
    assert plan["goal"] == {"x": 0.0, "y": 0.4, "phi": pytest.approx(np.radians(150)), "ydot": 0.0}
    rel = plan["release"]
    assert set(rel) == {"theta", "theta_dot", "radius", "flight_time", "time"}
    assert abs(rel["theta"] - 0.346) < 0.03 and abs(rel["theta_dot"] - 9.28) < 0.15
    assert set(plan["margins"]) == {"N", "M_A", "M_B", "theta", "theta_dot", "tau"}
    assert all(v > 0 for v in plan["margins"].values())
    assert set(plan["part"]) == {"mass", "inertia", "d", "l_A", "l_B"} and plan["gravity"] == 9.81
    s = plan["samples"]
    assert len(s["t"]) >= 200 and all(len(s[k]) == len(s["t"]) for k in ("theta", "theta_dot", "theta_ddot", "tau"))
    assert s["t"][0] == 0.0 and s["t"][-1] == pytest.approx(rel["time"])
    assert s["theta_dot"][0] == pytest.approx(0.0, abs=1e-9)
    # the release state — the samples' last point — reproduces the goal through the flight model
    u = [s["theta"][-1], s["theta_dot"][-1], rel["radius"], rel["flight_time"]]
    z = flight_map(u, plan["part"]["d"], plan["gravity"])
    err_z = z - [0.0, 0.4, np.radians(150), 0.0]
    err_z[2] = wrap_angle(err_z[2])
    assert np.max(np.abs(err_z)) < 1e-6
    assert plan["start"]["theta"] == pytest.approx(s["theta"][0])
    assert plan["solve_time_s"] > 0


def test_the_papers_sqp_is_a_method(capsys):
    code, out, err = run(capsys, "plan", "--goal", "0", "0.4", "150", "0", "--json", "--method", "sqp", "--starts", "4")
    assert code == 0, err
    plan = json.loads(out)
    assert plan["method"] == "sqp" and plan["feasible"] and "certificate" not in plan
    assert len(plan["solver"]["start_objectives"]) == 4


def test_ydot_window_json(capsys):
    code, out, err = run(capsys, "plan", "--ydot-window", "0", "0.4", "150", "--json")
    assert code == 0, err
    w = json.loads(out)
    assert len(w["windows"]) == 1 and w["windows"][0][0] < 0 < w["windows"][0][1]
    assert len(w["grid"]) == len(w["margin"]) and 0.0 in w["grid"]
    inside = [m for v, m in zip(w["grid"], w["margin"]) if w["windows"][0][0] <= v <= w["windows"][0][1]]
    assert inside and all(m > 0 for m in inside)
    assert all(m is None or m <= 0 for v, m in zip(w["grid"], w["margin"]) if v > w["windows"][0][1])


def test_the_summary_says_what_the_json_says(capsys):
    """The table a person reads states the same plan as ``--json``: status, release, every margin, the bound."""
    code, out, _ = run(capsys, "plan", "--goal", "0", "0.4", "150", "0")
    assert code == 0
    code, js, _ = run(capsys, "plan", "--goal", "0", "0.4", "150", "0", "--json")
    plan = json.loads(js)
    lines = {line[:10].strip(): line[10:] for line in out.splitlines() if not line.startswith("  ")}
    assert lines["status"] == plan["status"] == "optimal"
    rel = plan["release"]
    assert lines["release"] == (f"θ_t = {rel['theta']:.4f} rad ({np.degrees(rel['theta']):.2f}°), θ̇_t = {rel['theta_dot']:.3f} "
                                f"rad/s, r = {rel['radius'] * 1e3:.1f} mm, t_f = {rel['flight_time']:.4f} s")
    shown = {line.split()[0]: float(line.split()[1]) for line in out.splitlines() if line.startswith("  ")}
    scale = {"N": 1.0, "M_A": 1e3, "M_B": 1e3, "theta": np.degrees(1.0), "theta_dot": 1.0, "tau": 1.0}  # N, mN·m, °, rad/s, N·m
    assert shown == {k: pytest.approx(v * scale[k], abs=5e-4) for k, v in plan["margins"].items()}
    bound = plan["certificate"]["upper_bound"]
    assert f"of the bound {bound:.4f} set by the release instant" in lines["optimal"]
    assert any(b["name"] in lines["binding"] for b in plan["binding"])


def test_unreachable_goal_exits_1_with_the_reason(capsys):
    code, out, err = run(capsys, "plan", "--goal", "2", "0", "120", "-4", "--json")
    assert code == 1
    plan = json.loads(out)
    assert plan["status"] == "infeasible" and plan["feasible"] is False
    assert "exceeds θ̇_max 12.57 rad/s" in plan["reason"]
    assert err.count("\n") == 1 and "infeasible" in err


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["plan", "--goal", "0", "0.4", "150"], "expected 4 arguments"),
        (["plan", "--goal", "0", "zero", "150", "0"], "not a number"),
        (["plan", "--goal", "0", "inf", "150", "0"], "not a finite number"),
        (["plan", "--goal", "0", "0.4", "150", "0", "--objective", "fast"], "invalid choice"),
        (["plan", "--goal", "0", "0.4", "150", "0", "--objective", "paper"], "needs --method sqp"),
        (["plan", "--goal", "0", "0.4", "150", "0", "--ydot-window", "0", "0.4", "150"], "not allowed with"),
        (["plan", "--goal", "0", "0.4", "150", "0", "--cell", "no/such/cell.yaml"], "no/such/cell.yaml: file not found"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, fragment):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert out == ""


def test_bad_layout_file_points_at_the_line(capsys, tmp_path):
    bad = tmp_path / "cell.yaml"
    bad.write_text("name: x\narm:\n  plate: {length_mm: -620}\n")
    code, out, err = run(capsys, "plan", "--goal", "0", "0.4", "150", "0", "--cell", str(bad))
    assert code == 2 and out == ""
    assert f"{bad}:3:11: arm.plate.length_mm: must be > 0 (got -620)" in err.splitlines()


@pytest.mark.slow
def test_console_script_runs():
    """The command pip installs (not ``python -m``): it must be there, and it must plan."""
    proc = cell_process("plan", "--goal", "0", "0.4", "150", "0", "--json", "--starts", "2", script=True)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["feasible"] is True

"""`cell inspect` and `cell report` on a run's log."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cell.run import RunOptions, run_job
from tests.conftest import run_cli

pytestmark = pytest.mark.slow  # every test here runs a whole job

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    out = tmp_path_factory.mktemp("inspect") / "paper.mcap"
    run_job(ROOT / "tasks" / "paper_throw.yaml", out, RunOptions(images=True))
    return out


def test_inspect_lists_topics_span_and_outcome(log, capsys):
    code, out, _ = run_cli(capsys, "inspect", str(log))
    assert code == 0
    assert "/arm/state" in out and "foxglove.SceneUpdate" in out and "tasks/paper_throw.yaml" in out
    assert "#1 block → pallet_A[0]: placed" in out and "run succeeded" in out
    code, out, _ = run_cli(capsys, "inspect", str(log), "--json")
    info = json.loads(out)
    assert code == 0 and info["success"] is True and info["topics"]["/learning"]["count"] == info["parts"][0]["trials"]
    assert info["time_span_s"][1] > info["time_span_s"][0] >= 0


def test_inspect_bad_file_is_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    code, _, err = run_cli(capsys, "inspect", str(bad))
    assert code == 2 and err.strip().count("\n") == 0
    code, _, err = run_cli(capsys, "inspect", str(tmp_path / "none.mcap"))
    assert code == 2 and "not found" in err


def test_report_writes_the_figures(log, tmp_path, capsys):
    out = tmp_path / "figs"
    code, stdout, _ = run_cli(capsys, "report", str(log), "-o", str(out))
    assert code == 0
    for name in ("arm.png", "learning.png", "grasp.png", "flights.png", "timeline.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    from cell.commands.report import collect

    drawn = collect(log)  # the timeline's bars: every part's cycle, its phases from its arrival on
    assert drawn["cycles"] and set(drawn["cycles"]) == set(drawn["names"])
    for c in drawn["cycles"].values():
        assert c["start_s"] == c["arrival_s"] + c["wait_s"] and c["end_s"] > c["start_s"]
    code, _, err = run_cli(capsys, "report", str(log), "-o", str(out))  # never overwrite without --force
    assert code == 2 and "--force" in err
    assert run_cli(capsys, "report", str(log), "-o", str(out), "--force")[0] == 0


def test_cell_run_defaults_to_the_sorting_demo():
    from cell.cli import build_parser
    from cell.run import DEFAULT_JOB

    args = build_parser().parse_args(["run"])
    assert args.job is None and DEFAULT_JOB.name == "sort_three.yaml" and DEFAULT_JOB.is_file()

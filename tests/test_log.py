"""The MCAP writer: Foxglove schemas by full name, JSON with JSON Schema, one clock, safe on failure, no overwrite."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cell.log import LogExistsError, McapLog
from cell.log import foxglove as fx
from cell.log.read import is_finished, iter_log, read_summary

ROOT = Path(__file__).resolve().parents[1]


def test_round_trip_with_full_schema_names(tmp_path):
    path = tmp_path / "a.mcap"
    with McapLog(path) as log:
        log.write_proto("/tf", fx.frame_transforms(10, [("world", "arm", (0, 0, 0), (0, 0, 0, 1))]), 10)
        log.write_proto("/events", fx.log_event(20, "warning", "run", "hello"), 20)
        log.write_json("/learning", "cell.LearningTrial", {"trial": 1, "x": 0.5}, 30)
        log.attach("tasks/job.yaml", b"name: x\n")
        log.metadata("run", {"seed": 3})
    summary = read_summary(path)
    names = sorted(s.name for s in summary.schemas.values())
    assert names == ["cell.LearningTrial", "foxglove.FrameTransforms", "foxglove.Log"]
    messages = list(iter_log(path))
    assert [m.topic for m in messages] == ["/tf", "/events", "/learning"]
    assert messages[0].message.transforms[0].rotation.w == 1.0
    assert messages[1].message.message == "hello" and messages[2].message == {"trial": 1, "x": 0.5}
    schema = next(s for s in summary.schemas.values() if s.name == "cell.LearningTrial")
    assert schema.encoding == "jsonschema" and json.loads(schema.data)["title"] == "cell.LearningTrial"


def test_time_never_goes_back_on_a_channel_and_nan_is_refused(tmp_path):
    with McapLog(tmp_path / "b.mcap") as log:
        log.write_json("/a", "cell.Contact", {"t": 1}, 100)
        log.write_json("/b", "cell.Contact", {"t": 1}, 50)  # another channel may be behind
        with pytest.raises(ValueError, match="backwards"):
            log.write_json("/a", "cell.Contact", {"t": 1}, 99)
        with pytest.raises(ValueError):
            log.write_json("/a", "cell.Contact", {"t": float("nan")}, 200)


def test_never_overwrites_without_force(tmp_path):
    path = tmp_path / "c.mcap"
    path.write_bytes(b"keep")
    with pytest.raises(LogExistsError):
        McapLog(path)
    assert path.read_bytes() == b"keep"
    McapLog(path, force=True).close()
    assert is_finished(path)


def test_a_writer_that_dies_leaves_what_it_flushed(tmp_path):
    path = tmp_path / "d.mcap"
    log = McapLog(path, flush_interval_s=3600)  # no background flush during the test: only the explicit one
    for i in range(50):
        log.write_json("/arm/state", "cell.ArmState", {"i": i}, i)
    log.flush()
    log.write_json("/arm/state", "cell.ArmState", {"i": 50}, 50)  # still in the open chunk: lost with the process
    assert not is_finished(path) and read_summary(path) is None
    assert [m.message["i"] for m in iter_log(path)] == list(range(50))
    log.close()


@pytest.mark.slow
def test_sigterm_finishes_the_log(tmp_path):
    out = tmp_path / "term.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "cell.cli", "run", str(ROOT / "tasks" / "paper_throw.yaml"),
                             "-o", str(out), "--no-images"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            encoding="utf-8", errors="replace")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:  # until the compiled job is on disk
        if out.exists() and out.stat().st_size > 20_000:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (0, 130), err
    assert is_finished(out) and read_summary(out) is not None
    assert sum(1 for _ in iter_log(out)) > 0

"""The MCAP writer: Foxglove schemas by full name, JSON with JSON Schema, one clock, safe on failure, no overwrite."""

from __future__ import annotations

import errno
import json
import os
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


# --------------------------------------------------------------------------- a disk that fills up


class _FullAfter:
    """``os.write`` of a disk with ``room`` bytes left: writes what fits, then ENOSPC (as a real full disk does)."""

    def __init__(self, room: int):
        self.room, self.real = room, os.write

    def __call__(self, fd, data):
        if self.room <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        n = self.real(fd, bytes(data[:self.room]))
        self.room -= n
        return n


def test_a_full_disk_cuts_the_log_at_its_last_whole_record(tmp_path, monkeypatch):
    """The first refused write raises LogWriteError (once), later ones are dropped, close says where it is cut,
    and the file reads back every message flushed before the disk filled."""
    from cell.log import LogWriteError
    from cell.log import writer

    path = tmp_path / "full.mcap"
    log = McapLog(path, flush_interval_s=3600)
    for i in range(20):
        log.write_json("/arm/state", "cell.ArmState", {"i": i}, i)
    log.flush()
    size = path.stat().st_size
    monkeypatch.setattr(writer.os, "write", _FullAfter(room=100))  # the next chunk does not fit
    for i in range(20, 40):
        log.write_json("/arm/state", "cell.ArmState", {"i": i}, i)
    with pytest.raises(LogWriteError, match="No space left on device") as raised:
        log.flush()
    assert raised.value.filename == str(path) and f"cut at {size} bytes" in str(raised.value)
    log.write_json("/arm/state", "cell.ArmState", {"i": 99}, 99)  # dropped, not raised again
    log.close()
    assert log.failure is not None and f"cut at {size} bytes" in log.failure
    assert path.stat().st_size == size  # the half-written chunk is gone
    assert not is_finished(path) and [m.message["i"] for m in iter_log(path)] == list(range(20))


def test_the_flusher_thread_never_raises_a_refused_write(tmp_path, monkeypatch):
    """What the background flush meets is raised by the run's next write (no 'Exception in thread mcap-flush')."""
    from cell.log import LogWriteError
    from cell.log import writer

    log = McapLog(tmp_path / "bg.mcap", flush_interval_s=3600)
    log.write_json("/arm/state", "cell.ArmState", {"i": 0}, 0)
    monkeypatch.setattr(writer.os, "write", _FullAfter(room=0))
    assert log._flush_if_due() is False  # the flusher's own turn: recorded, not raised
    with pytest.raises(LogWriteError):
        log.write_json("/arm/state", "cell.ArmState", {"i": 1}, 1)
    log.close()


def test_a_log_whose_header_cannot_be_written_leaves_no_file(tmp_path, monkeypatch):
    from cell.log import LogWriteError
    from cell.log import writer

    monkeypatch.setattr(writer.os, "write", _FullAfter(room=0))
    with pytest.raises(LogWriteError, match="nothing was logged"):
        McapLog(tmp_path / "none.mcap")
    assert not (tmp_path / "none.mcap").exists()


def test_the_runs_own_next_write_flushes_once_the_interval_is_over(tmp_path, monkeypatch):
    """However late the flusher thread is scheduled, a message waits at most one interval (plus the run's next write)."""
    from cell.log import writer

    path = tmp_path / "due.mcap"
    log = McapLog(path, flush_interval_s=3600)  # the flusher thread sleeps through the test
    log.write_json("/arm/state", "cell.ArmState", {"i": 0}, 0)
    assert list(iter_log(path)) == []
    later = time.monotonic() + 3601.0
    monkeypatch.setattr(writer.time, "monotonic", lambda: later)  # the interval is over
    log.write_json("/arm/state", "cell.ArmState", {"i": 1}, 1)  # this write flushes both
    assert [m.message["i"] for m in iter_log(path)] == [0, 1]
    log.close()


def test_two_writers_never_share_a_file(tmp_path):
    """Created exclusively: a second writer is refused, with --force too while the first is writing; never replaces it."""
    path = tmp_path / "one.mcap"
    first = McapLog(path)
    with pytest.raises(LogExistsError, match="exists"):
        McapLog(path)
    with pytest.raises(LogExistsError, match="another command is writing"):
        McapLog(path, force=True)
    first.write_json("/arm/state", "cell.ArmState", {"i": 0}, 0)
    first.close()
    assert [m.message for m in iter_log(path)] == [{"i": 0}]
    for device in ("/dev/null", "/dev/full"):  # --force replaces a regular file only, never a device
        with pytest.raises(LogExistsError, match="not a regular file"):
            McapLog(device, force=True)
        assert Path(device).exists()


def test_a_read_only_disk_is_a_write_failure_of_the_machine(tmp_path, capsys, monkeypatch):
    """A log that cannot be created on a read-only file system: one line naming it, exit 1 (the machine, not a bad
    name: exit 2 is for those), and no file."""
    from cell import output_files
    from conftest import ROOT, run_cli

    out = tmp_path / "ro.mcap"
    real = output_files.os.open

    def read_only(path, flags, *mode):
        if str(path) == str(out) and flags & os.O_CREAT:
            raise OSError(errno.EROFS, os.strerror(errno.EROFS))
        return real(path, flags, *mode)

    monkeypatch.setattr(output_files.os, "open", read_only)
    code, _, err = run_cli(capsys, "run", str(ROOT / "tasks" / "paper_throw.yaml"), "--no-images", "-o", str(out))
    assert code == 1 and err.splitlines() == [f"{out}: Read-only file system"], err
    assert not out.exists()

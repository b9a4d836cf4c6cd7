"""Crash safety of a run's log: killed at random moments by SIGINT, SIGTERM or SIGKILL, it is always readable."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cell.log import McapLog, interrupts_between_records
from cell.log.read import is_finished, iter_log, read_summary
from cell.log.writer import _record
from tests.conftest import run_cli

ROOT = Path(__file__).resolve().parents[1]
JOB = str(ROOT / "tasks" / "paper_throw.yaml")


def test_a_signal_inside_a_write_waits_for_its_end(tmp_path):
    log = McapLog(tmp_path / "w.mcap")
    with interrupts_between_records():
        with pytest.raises(KeyboardInterrupt):
            with _record():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # the handler has run by now: it deferred the interrupt
                log.write_json("/arm/state", "cell.ArmState", {"i": 0}, 0)  # still written whole
                reached = True
        assert reached
        with pytest.raises(KeyboardInterrupt):  # outside a write, at once
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
    log.close()
    assert [m.message for m in iter_log(tmp_path / "w.mcap")] == [{"i": 0}]


def test_what_was_written_reaches_the_disk_within_the_flush_interval(tmp_path):
    """The bound on a SIGKILL's loss: a message written and then nothing more is on disk one interval later."""
    path = tmp_path / "idle.mcap"
    log = McapLog(path, flush_interval_s=0.2)
    log.write_json("/arm/state", "cell.ArmState", {"i": 0}, 0)
    assert list(iter_log(path)) == []  # still in the open chunk
    time.sleep(0.6)  # the run computes without writing: the flusher writes it out all the same
    assert [m.message for m in iter_log(path)] == [{"i": 0}] and not is_finished(path)
    log.close()
    assert is_finished(path) and read_summary(path).statistics.message_count == 1


def _kill_once(out: Path, sig: int, delay_s: float) -> tuple[int, str]:
    proc = subprocess.Popen([sys.executable, "-m", "cell.cli", "run", JOB, "-o", str(out), "--no-images"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, encoding="utf-8", errors="replace")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None and not out.exists():
        time.sleep(0.01)
    time.sleep(delay_s)
    if proc.poll() is None:
        proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    return proc.returncode, stderr


def test_killed_at_random_moments_the_log_is_always_readable(tmp_path, capsys):
    """Six kills at seeded random moments after the log appears; SIGINT/SIGTERM finish it, SIGKILL cuts it."""
    rng = np.random.default_rng(2026)
    signals = [signal.SIGINT, signal.SIGTERM, signal.SIGKILL, signal.SIGINT, signal.SIGTERM, signal.SIGKILL]
    cut_short = interrupted = 0
    for k, sig in enumerate(signals):
        out = tmp_path / f"kill{k}.mcap"
        # the log appears once the job has loaded; the run is over ~3 s later (less on a fast machine)
        latest = 1.5 if sig == signal.SIGKILL else 2.5
        returncode, stderr = _kill_once(out, sig, float(rng.uniform(0.0, latest)))
        assert out.exists()
        messages = list(iter_log(out))  # decodes every message that reached the disk
        if sig == signal.SIGKILL:
            assert returncode in (-signal.SIGKILL, 0)
            cut_short += not is_finished(out)
        else:
            # 130: interrupted and finished the log; 0: done before the signal; -sig: it came while the process was
            # exiting after the run (its handlers gone), the log already finished
            assert returncode in (0, 130, -sig), stderr
            if returncode != -sig:
                assert "Traceback" not in stderr, stderr
            interrupted += returncode == 130
            assert is_finished(out) and read_summary(out) is not None  # finished: summary and indexes
            assert len(messages) == read_summary(out).statistics.message_count
        code, stdout, err = run_cli(capsys, "inspect", str(out))
        assert code == 0 and "Traceback" not in err, err
        times: dict[str, int] = {}
        for m in messages:
            assert m.log_time >= times.get(m.topic, 0)
            times[m.topic] = m.log_time
    assert cut_short >= 1  # the SIGKILLs did cut a file short (the check above saw unfinished files)
    assert interrupted >= 1  # and a SIGINT or SIGTERM did stop a run under way

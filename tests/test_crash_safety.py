"""Crash safety of a run's log: killed at random moments by SIGINT, SIGTERM or SIGKILL, it is always readable."""

from __future__ import annotations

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
from conftest import ROOT, run_cli

JOB = str(ROOT / "tasks" / "paper_throw.yaml")


def test_a_signal_inside_a_write_waits_for_its_end(tmp_path):
    log = McapLog(tmp_path / "w.mcap")
    with interrupts_between_records():
        with pytest.raises(KeyboardInterrupt):
            with _record():
                signal.raise_signal(signal.SIGTERM)  # its handler has run when this returns: it deferred the interrupt
                log.write_json("/arm/state", "cell.ArmState", {"i": 0}, 0)  # still written whole
                reached = True
        assert reached
        with pytest.raises(KeyboardInterrupt):  # outside a write, at once
            signal.raise_signal(signal.SIGINT)
    log.close()
    assert [m.message for m in iter_log(tmp_path / "w.mcap")] == [{"i": 0}]


def test_what_was_written_reaches_the_disk_while_the_writer_is_idle(tmp_path):
    """What bounds a SIGKILL's loss: a message written and then nothing more reaches the disk by the flusher alone.
    (How soon is the flush interval on an idle machine; the test waits for the flusher however busy this one is.)"""
    path = tmp_path / "idle.mcap"
    log = McapLog(path, flush_interval_s=0.2)
    log.write_json("/arm/state", "cell.ArmState", {"i": 0}, 0)
    assert list(iter_log(path)) == []  # still in the open chunk
    deadline = time.monotonic() + 120  # only so that a broken flusher fails the test instead of hanging it
    while not list(iter_log(path)) and time.monotonic() < deadline:
        time.sleep(0.05)  # the run computes without writing: the flusher writes it out all the same
    assert [m.message for m in iter_log(path)] == [{"i": 0}] and not is_finished(path)
    log.close()
    assert is_finished(path) and read_summary(path).statistics.message_count == 1


def _kill_once(out: Path, sig: int, delay_s: float, flushed: bool = False) -> tuple[int, str]:
    """Run the paper's job and send ``sig`` ``delay_s`` after its log appears (``flushed``: after something of it
    reached the disk — the compiled job is flushed at once, and the run goes on for seconds after)."""
    proc = subprocess.Popen([sys.executable, "-m", "cell.cli", "run", JOB, "-o", str(out), "--no-images"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, encoding="utf-8", errors="replace")
    deadline = time.monotonic() + 600  # only so that a run that never starts fails the test instead of hanging it
    while time.monotonic() < deadline and proc.poll() is None and not (out.exists() and (not flushed or out.stat().st_size)):
        time.sleep(0.01)
    time.sleep(delay_s)
    if proc.poll() is None:
        proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    return proc.returncode, stderr


@pytest.mark.slow
def test_killed_at_random_moments_the_log_is_always_readable(tmp_path, capsys):
    """Six kills at seeded random moments after the log appears; SIGINT/SIGTERM finish it, SIGKILL cuts it."""
    rng = np.random.default_rng(2026)
    signals = [signal.SIGINT, signal.SIGTERM, signal.SIGKILL, signal.SIGINT, signal.SIGTERM, signal.SIGKILL]
    cut_short = interrupted = 0
    for k, sig in enumerate(signals):
        out = tmp_path / f"kill{k}.mcap"
        # the log appears once the job has loaded; the run is over ~3 s later (less on a fast machine). The first
        # SIGINT comes as soon as it appears (while the job compiles), the first SIGKILL as soon as the compiled job
        # is on disk: one of each is sure to land in a run under way, however fast or busy the machine; the others
        # at random moments
        latest = 1.5 if sig == signal.SIGKILL else 2.5
        delay = float(rng.uniform(0.0, latest))
        returncode, stderr = _kill_once(out, sig, 0.0 if k in (0, 2) else delay, flushed=k == 2)
        if not out.exists():  # the signal came while the log was being created: then no log at all, not an empty one
            assert sig != signal.SIGKILL and returncode == 130, stderr
            continue
        if out.stat().st_size == 0:  # killed outright before its first flush: nothing to read, and inspect says so
            assert sig == signal.SIGKILL
            code, _, err = run_cli(capsys, "inspect", str(out))
            assert code == 2 and err.strip() == f"{out}: the file is empty, not an MCAP log", err
            continue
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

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
from cell.signals import protected
from conftest import ROOT, run_cli

JOB = str(ROOT / "tasks" / "paper_throw.yaml")


def test_a_signal_inside_a_write_waits_for_its_end(tmp_path):
    log = McapLog(tmp_path / "w.mcap")
    with interrupts_between_records():
        with pytest.raises(KeyboardInterrupt):
            with protected():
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
    proc = subprocess.Popen([sys.executable, "-m", "cell", "run", JOB, "-o", str(out), "--no-images"],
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
            # 130: interrupted and finished the log; 0: done before the signal (the handlers stay to the end: never -sig)
            assert returncode in (0, 130), stderr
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


# --------------------------------------------------------------------------- signals at any moment, start-up included


def _blocked_until_cell_takes_them() -> None:
    """In the child before exec: SIGINT and SIGTERM held back until cell.signals.install takes them over.

    A signal in the ~30 ms before Python runs cell's first line meets Python's own handlers (a traceback from
    site.py); holding it back makes the verdict the same whatever the moment meets — the imports, the compile,
    the simulation or the log's close — on a quiet or a busy machine. Installing unblocks them.
    """
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})


def _alive_in_group(pgid: int) -> list[int]:
    """The processes of group ``pgid`` that are not zombies."""
    alive = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                alive.append(int(entry.name))
    return alive


def _signalled(argv: list[str], out: Path | None, moment_s: float, sig: int, group: bool, cwd: Path):
    proc = subprocess.Popen([sys.executable, "-m", "cell", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, encoding="utf-8", errors="replace", cwd=cwd, start_new_session=True,
                            preexec_fn=_blocked_until_cell_takes_them)
    return proc, (moment_s, sig, group, out)


COMMANDS = {"run": ["run", JOB, "--no-images", "-o"], "compile": ["compile", str(ROOT / "tasks" / "sort_three.yaml")]}


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_ctrl_c_and_sigterm_at_any_moment(command, tmp_path, capsys):
    """SIGINT and SIGTERM 0.2, 0.5, 1, 2 and 5 s into `cell run` and `cell compile`, to the process and to its group:
    exit 130 (or the command's own result, if it was done), one line, never a traceback, never ignored, a readable
    log whenever one was opened, and no process of its group left behind."""
    seen = set()
    for moment in (0.2, 0.5, 1.0, 2.0, 5.0):
        started = []
        for sig in (signal.SIGINT, signal.SIGTERM):
            for group in (False, True):
                out = tmp_path / f"{command}-{moment}-{sig.name}-{group}.mcap"
                argv = COMMANDS[command] + ([str(out)] if command == "run" else [])
                started.append(_signalled(argv, out if command == "run" else None, moment, sig, group, tmp_path))
        t0 = time.monotonic()
        time.sleep(moment)
        for proc, (_, sig, group, _) in started:
            if proc.poll() is None:
                (os.killpg if group else os.kill)(proc.pid, sig)
        for proc, (moment_s, sig, group, out) in started:
            _, err = proc.communicate(timeout=300)  # only so that a broken build fails instead of hanging
            what = f"{command}, {sig.name} to the {'group' if group else 'process'} at {moment_s} s"
            assert proc.returncode in (0, 130), (what, proc.returncode, err)
            assert "Traceback" not in err and "Exception" not in err, (what, err)
            if proc.returncode == 130:
                seen.add(moment_s)
                assert len(err.splitlines()) == 1 and "interrupted" in err, (what, err)
            deadline = time.monotonic() + 60  # the compiler's workers die with their parent, at once
            while _alive_in_group(proc.pid) and time.monotonic() < deadline:
                time.sleep(0.05)
            assert not _alive_in_group(proc.pid), (what, "left processes behind")
            if out is not None and out.exists():
                code, _, inspect_err = run_cli(capsys, "inspect", str(out))
                assert code == 0, (what, inspect_err)
        assert time.monotonic() - t0 < 300
    assert 0.2 in seen  # the earliest signals did interrupt (a command cannot be done 0.2 s in)


def test_a_library_that_catches_baseexception_around_an_import_cannot_swallow_ctrl_c(tmp_path):
    """trimesh imports its optional dependencies in `try: ... except BaseException`, so a Ctrl-C raised inside them
    is caught and the import goes on. Under cell's handler a signal waits for the outermost import to end."""
    (tmp_path / "swallows.py").write_text(
        "import signal\ntry:\n    signal.raise_signal(signal.SIGINT)  # arrives while this module imports\n"
        "    import json\nexcept BaseException:\n    pass  # what trimesh does\nDONE = True\n")
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from cell import signals; signals.install()\n"
            "with signals.finishing():\n"
            "    try:\n        import swallows\n    except KeyboardInterrupt:\n"
            "        print('delivered after the import', sys.modules['swallows'].DONE)\n"
            "        sys.exit(0)\n"
            "print('swallowed'); sys.exit(1)\n")
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "delivered after the import True", proc.stdout + proc.stderr
    # without cell's handler the same module swallows it: the reason for the hook
    plain = subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {str(tmp_path)!r}); import swallows; "
                            "print('swallowed')"], capture_output=True, text=True, timeout=120)
    assert plain.stdout.strip() == "swallowed"


def test_the_handlers_are_in_place_before_anything_heavy_is_imported():
    code = ("import runpy, sys\nimport cell.signals as s\nreal = s.install\n"
            "def install():\n    print(sorted(m for m in ('numpy', 'scipy', 'trimesh', 'pydantic', 'yaml', 'cell.cli') "
            "if m in sys.modules))\n    real()\n"
            "s.install = install\nsys.argv = ['cell', 'schema', 'part']\nrunpy.run_module('cell', run_name='__main__')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.splitlines()[0] == "[]", proc.stdout[:200] + proc.stderr


# --------------------------------------------------------------------------- a full disk, /dev/full


def _file_size_limit(limit: int):
    """The child may write files of at most ``limit`` bytes: past it a write fails with EFBIG (as on a full disk)."""
    def limit_files() -> None:
        import resource

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # else the kernel ends the process instead of failing the write
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return limit_files


@pytest.mark.slow
def test_a_disk_that_fills_up_stops_the_run_with_its_verdict_so_far(tmp_path, capsys):
    """The log is cut at its last whole record and reads back; one line says where; exit 1; no thread's traceback."""
    out = tmp_path / "full.mcap"
    proc = subprocess.run([sys.executable, "-m", "cell", "run", JOB, "-o", str(out), "--no-images"], capture_output=True,
                          text=True, timeout=600, preexec_fn=_file_size_limit(300_000))
    assert proc.returncode == 1 and "Traceback" not in proc.stderr and "Exception" not in proc.stderr, proc.stderr
    line, = proc.stderr.splitlines()
    assert f"{out}: cannot write the log (File too large): it is cut at" in line and "the run stopped there" in line
    assert "LOG CUT SHORT" in proc.stdout  # the verdict so far, with the table
    assert out.stat().st_size <= 300_000 and not is_finished(out)
    code, stdout, err = run_cli(capsys, "inspect", str(out))
    assert code == 0 and "no summary: the run did not finish" in stdout, err
    figs = tmp_path / "figs"  # and the report of a finished log onto a disk with no room for its figures
    good = tmp_path / "good.mcap"
    assert subprocess.run([sys.executable, "-m", "cell", "run", JOB, "-o", str(good), "--no-images"], capture_output=True,
                          timeout=600).returncode == 0
    proc = subprocess.run([sys.executable, "-m", "cell", "report", str(good), "-o", str(figs)], capture_output=True,
                          text=True, timeout=600, preexec_fn=_file_size_limit(20_000))
    assert proc.returncode == 1 and len(proc.stderr.splitlines()) == 1 and "cannot draw the figures" in proc.stderr, proc.stderr
    assert not figs.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".figs")]


@pytest.mark.slow
def test_standard_output_on_a_full_device(tmp_path):
    good = tmp_path / "good.mcap"
    with open(os.devnull, "w") as null:
        assert subprocess.run([sys.executable, "-m", "cell", "run", JOB, "-o", str(good), "--no-images"], stdout=null,
                              timeout=600).returncode == 0
    for argv in (["inspect", str(good)], ["validate", str(ROOT / "parts" / "block.yaml")], ["schema"]):
        with open("/dev/full", "w") as full:
            proc = subprocess.run([sys.executable, "-m", "cell", *argv], stdout=full, stderr=subprocess.PIPE, text=True,
                                  timeout=600)
        assert proc.returncode == 1, (argv, proc.stderr)
        assert proc.stderr.splitlines() == ["cell: cannot write to standard output (No space left on device): the "
                                            "output is cut short"], (argv, proc.stderr)


@pytest.mark.parametrize("moment", ["header written", "flusher started"])
def test_a_signal_while_the_log_is_created_leaves_no_file(tmp_path, monkeypatch, moment):
    """A Ctrl-C the instant the log's header reaches the disk (the file then holds bytes, but nothing of the run):
    no file is left — neither a header-only file nor an unclosed one — and the interrupt still stops the run."""
    import threading

    from cell.log import writer
    from cell.run.runner import RunOptions, run_job

    out = tmp_path / "created.mcap"
    if moment == "header written":
        real = writer.Writer.start

        def start(self, *a, **k):
            real(self, *a, **k)
            assert out.stat().st_size > 0
            signal.raise_signal(signal.SIGINT)
        monkeypatch.setattr(writer.Writer, "start", start)
    else:
        real = threading.Thread.start

        def start(self):
            real(self)
            if self.name == "mcap-flush":
                signal.raise_signal(signal.SIGINT)
        monkeypatch.setattr(threading.Thread, "start", start)
    with pytest.raises(KeyboardInterrupt), interrupts_between_records():
        run_job(JOB, out, RunOptions(images=False))
    assert not out.exists()


def test_a_signal_after_the_command_is_done_exits_with_its_result(tmp_path):
    """Once the exit code is known, a late SIGTERM or SIGINT — while the exit hooks run (a slow one here), or in the
    interpreter's last instants — ends the process with that code, at once: not -15, not 130, not ignored."""
    code = ("import atexit, os, signal, sys, time\nfrom cell import signals\nsignals.install()\n"
            "atexit.register(lambda: (print('hooks', flush=True), time.sleep(60)))  # runs before cell's last hook\n"
            "signals.done(1)\nsys.exit(1)\n")
    for sig in (signal.SIGTERM, signal.SIGINT):
        proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert proc.stdout.readline() == "hooks\n"  # in the slow exit hook now
        started = time.monotonic()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 1 and err == "", (sig, proc.returncode, err)
        assert time.monotonic() - started < 50  # at once, not after the hook's 60 s (bound far from any busy machine)


def test_a_signal_while_stderr_is_hidden_still_says_so(tmp_path):
    """SIGTERM during `import pybullet`, while fd 2 is /dev/null to keep pybullet's banner off stderr (the moment of
    `cell run` 2 s in on a busy machine, where a run once exited 130 with nothing on stderr): still the one line."""
    script = tmp_path / "signal_in_pybullet_import.py"
    script.write_text(
        "import importlib, os, signal\n"
        "from cell import signals\n"
        "signals.install()\n"
        "real = signals._import\n"
        "def import_and_signal(name, *args, **kwargs):\n"
        "    if name == 'pybullet':  # stderr is /dev/null from here until pybullet is imported\n"
        "        os.kill(os.getpid(), signal.SIGTERM)\n"
        "    return real(name, *args, **kwargs)\n"
        "signals._import = import_and_signal\n"
        "importlib.import_module('cell.sim.world')  # as the lazy package imports load it: not inside an import\n"
        "print('not interrupted')\n")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert (proc.returncode, proc.stdout, proc.stderr) == (130, "", "cell: interrupted (SIGTERM)\n")

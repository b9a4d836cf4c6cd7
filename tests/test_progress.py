"""Progress where the user waits: the compile reports each nest scored and each throw solved; a terminal shows it."""

from __future__ import annotations

import os
import pty
import subprocess
import sys
from pathlib import Path

from cell.task.compile.compiler import compile_job
from cell.task.compile.job import load_job

ROOT = Path(__file__).resolve().parents[1]
JOB = ROOT / "tasks" / "paper_throw.yaml"


def test_the_compile_reports_every_nest_and_every_throw():
    """Sorting three blocks: six (part, nest) pairs scored on the two worker processes, each reported as it ends."""
    events = []
    compiled = compile_job(load_job(ROOT / "tasks" / "sort_three.yaml"), progress=lambda event, **info: events.append((event, info)))
    assert compiled.feasible and {e for e, _ in events} == {"compile"}
    scores = [i for _, i in events if i["step"] == "score"]
    goals = [i for _, i in events if i["step"] == "goal"]
    total = scores[0]["total"]
    assert total >= 3 and [i["done"] for i in scores] == list(range(total + 1))  # one tick per nest, from the workers
    assert [i["done"] for i in goals] == list(range(1, len(compiled.goals) + 1))
    assert [i["goal"].order for i in goals] == [g.order for g in compiled.goals]


def _compile(stderr_tty: bool) -> tuple[int, str]:
    """`cell compile JOB` with stderr on a pseudo-terminal or a pipe: (exit code, what stderr showed)."""
    env = {**os.environ, "COLUMNS": "120", "TERM": "xterm"}
    cmd = [sys.executable, "-m", "cell.cli", "compile", str(JOB)]
    if not stderr_tty:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
        return proc.returncode, proc.stderr
    leader, follower = pty.openpty()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=follower, env=env)
    os.close(follower)
    shown = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        shown += chunk
    os.close(leader)
    return proc.wait(timeout=300), shown.decode("utf-8", "replace")


def test_a_terminal_shows_the_compile_and_a_pipe_shows_nothing():
    code, shown = _compile(stderr_tty=True)
    assert code == 0 and "compiling paper_throw: scoring nests" in shown and "solving throws" in shown, shown[-500:]
    code, shown = _compile(stderr_tty=False)
    assert code == 0 and shown == ""

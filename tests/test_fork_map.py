"""The compiler's process pool: results in order from a fixed split, and no orphans.

That a compile on it gives the same numbers in any process is `test_run`'s byte-for-byte reproducibility.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cell.task.compile.fork_map import fork_map
from conftest import ROOT, cell_process

_STARTED: list[int] = []


def _mark_start() -> None:
    _STARTED.append(os.getpid())


def _square(x: int) -> tuple[int, int, int]:
    return x * x, os.getpid(), len(_STARTED)


def test_results_come_back_in_order_from_a_fixed_split():
    """Worker k computes items k, k + 2, … and nothing else: by construction, whatever the machine's load."""
    out = fork_map(_square, list(range(7)), 2, chunk_start=_mark_start)
    assert [v for v, _, _ in out] == [x * x for x in range(7)]
    pids = [pid for _, pid, _ in out]
    assert os.getpid() not in pids and len(set(pids)) == 2  # two workers, neither of them this process
    assert len(set(pids[0::2])) == 1 and len(set(pids[1::2])) == 1  # worker k takes items k, k + 2, ...
    assert {started for _, _, started in out} == {1}  # each chunk began with chunk_start, once
    assert _STARTED == []  # in the workers, not here
    assert fork_map(_square, [3], 2) == [(9, os.getpid(), 0)]  # one item: no workers


def _fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three")
    return x


def test_a_worker_that_raises_raises_in_the_caller_and_leaves_no_worker():
    before = set(multiprocessing.active_children())
    with pytest.raises(ValueError, match="three"):
        fork_map(_fail_on_three, list(range(6)), 2)
    assert set(multiprocessing.active_children()) == before


def test_workers_die_with_their_caller(tmp_path):
    """A caller killed outright (SIGKILL: no clean-up at all) leaves no worker running."""
    script = tmp_path / "caller.py"
    pids = tmp_path / "pids"
    script.write_text(textwrap.dedent(f"""
        import os, time
        from cell.task.compile.fork_map import fork_map
        def work(x):
            with open({str(pids)!r}, "a") as f:
                f.write(f"{{os.getpid()}}\\n")
            time.sleep(60)
        fork_map(work, [0, 1], 2)
    """))
    caller = subprocess.Popen([sys.executable, str(script)], cwd=ROOT)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and (not pids.exists() or len(pids.read_text().split()) < 2):
        time.sleep(0.05)
    workers = [int(p) for p in pids.read_text().split()]
    assert len(workers) == 2
    os.kill(caller.pid, signal.SIGKILL)
    caller.wait()
    deadline = time.monotonic() + 60  # the kernel kills them at once; a busy machine may take a while to show it
    while time.monotonic() < deadline and any(_running(p) for p in workers):
        time.sleep(0.05)
    assert not any(_running(p) for p in workers)


def _running(pid: int) -> bool:
    """Alive and not a zombie waiting for init to reap it."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


@pytest.mark.slow
def test_a_compile_on_two_workers_gives_the_same_numbers_in_any_process():
    """``cell compile`` in a process of its own and a compile here after other work (cold programs, as a run
    starts) agree to the last bit: the pool's split and its cold start leave no trace in the results."""
    from cell.plan import reset_caches
    from cell.task.compile.compiler import compile_job
    from cell.task.compile.job import load_job
    from cell.task.compile.output import job_to_dict

    job = ROOT / "tasks/sort_three.yaml"
    proc = cell_process("compile", job, "--json")
    assert proc.returncode == 0, proc.stderr
    theirs = json.loads(proc.stdout)
    reset_caches()
    mine = json.loads(json.dumps(job_to_dict(compile_job(load_job(job)))))
    for d in (theirs, mine):
        d.pop("compile_time_s")
    assert mine == theirs and mine["feasible"]

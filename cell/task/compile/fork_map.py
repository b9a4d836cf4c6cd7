"""Map a function over items in forked worker processes: the compiler scores nests on two cores.

The compiler scores every nest of a cell before it assigns parts, each score
independent of the others and seconds long (the planner's ẏ windows): on two
cores that is half the wall time. Fork, not spawn: the workers start as copies
of the caller, with the loaded job, its meshes and the planner's compiled
programs already in memory, and only item numbers and results cross the pipe.

The split is fixed — worker k of n takes items k, k + n, k + 2n, … in order,
each run starting from ``chunk_start`` (the compiler resets the planner's
compiled programs there: a warm program differs from a cold one in the last
bits) — so the results depend on ``workers`` only, never on timing or on
which process ran what.

The workers leave signals to the caller: Ctrl-C (sent to the whole process
group) is ignored in them, and the caller's interrupt ends the pool; each
worker also asks the kernel to kill it when the caller dies (Linux), so a
caller killed outright leaves no orphans. Where fork is missing (Windows),
or for one worker or one item, the map runs in the caller, as it is.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import signal
from collections.abc import Callable, Sequence

_PR_SET_PDEATHSIG = 1
_JOB: tuple | None = None  # (fn, items, workers, chunk_start): what the forked workers find in their copy of the caller


def fork_map(fn: Callable, items: Sequence, workers: int, chunk_start: Callable | None = None) -> list:
    """``[fn(x) for x in items]`` on ``workers`` processes, in order (see the module docstring)."""
    global _JOB
    workers = min(workers, len(items))
    if workers <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return [fn(x) for x in items]
    _JOB = (fn, items, workers, chunk_start)
    try:
        with multiprocessing.get_context("fork").Pool(workers, initializer=_worker_start) as pool:
            chunks = pool.map(_run_chunk, range(workers), chunksize=1)
    finally:
        _JOB = None
    out = [None] * len(items)
    for k, results in enumerate(chunks):
        out[k::workers] = results
    return out


def _run_chunk(k: int) -> list:
    fn, items, workers, chunk_start = _JOB
    if chunk_start is not None:
        chunk_start()
    return [fn(x) for x in items[k::workers]]


def _worker_start() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the pool's own clean-up is all there is
        pass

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

``on_item`` (optional) is called in the caller after each item is done, in
the order items finish — for a progress display; it sees no results.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import signal
import threading
from collections.abc import Callable, Sequence

_PR_SET_PDEATHSIG = 1
_TOGETHER_S = 30.0  # s a chunk waits for the other workers to take theirs
_JOB: tuple | None = None  # (fn, items, workers, chunk_start, done): what the forked workers find in their copy


def fork_map(fn: Callable, items: Sequence, workers: int, chunk_start: Callable | None = None,
             on_item: Callable[[], None] | None = None) -> list:
    """``[fn(x) for x in items]`` on ``workers`` processes, in order (see the module docstring)."""
    global _JOB
    workers = min(workers, len(items))
    tick = on_item or (lambda: None)
    if workers <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        out = []
        for x in items:
            out.append(fn(x))
            tick()
        return out
    context = multiprocessing.get_context("fork")
    done = context.SimpleQueue() if on_item is not None else None  # a worker puts None there after each item
    # every chunk waits for the others to be taken: a worker that started first cannot take two (which ran the
    # whole map on one core on a busy machine); a worker lost on the way breaks the wait, it does not hang it
    together = context.Barrier(workers, timeout=_TOGETHER_S)
    _JOB = (fn, items, workers, chunk_start, done, together)
    try:
        with context.Pool(workers, initializer=_worker_start) as pool:
            pending = pool.map_async(_run_chunk, range(workers), chunksize=1)
            while done is not None and not pending.ready():
                pending.wait(0.1)
                while not done.empty():
                    done.get()
                    tick()
            chunks = pending.get()
        while done is not None and not done.empty():
            done.get()
            tick()
    finally:
        _JOB = None
    out = [None] * len(items)
    for k, results in enumerate(chunks):
        out[k::workers] = results
    return out


def _run_chunk(k: int) -> list:
    fn, items, workers, chunk_start, done, together = _JOB
    try:
        together.wait()
    except threading.BrokenBarrierError:  # another worker never came: run this chunk anyway
        pass
    if chunk_start is not None:
        chunk_start()
    out = []
    for x in items[k::workers]:
        out.append(fn(x))
        if done is not None:
            done.put(None)
    return out


def _worker_start() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the pool's own clean-up is all there is
        pass

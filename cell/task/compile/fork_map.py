"""Map a function over items in forked worker processes: the compiler scores nests on two cores.

The compiler scores every nest of a cell before it assigns parts, each score
independent of the others and seconds long (the planner's ẏ windows): on two
cores that is half the wall time. Fork, not spawn: the workers start as copies
of the caller, with the loaded job, its meshes and the planner's compiled
programs already in memory, and only results cross the pipe.

The split is fixed by construction: worker k of n is started with its chunk
number k and takes items k, k + n, k + 2n, … in order, each run starting from
``chunk_start`` (the compiler resets the planner's compiled programs there: a
warm program differs from a cold one in the last bits). No pool hands out the
chunks, so which process computes which item depends on ``workers`` only,
never on timing: the results are the same to the last bit on any machine.

The workers leave signals to the caller: Ctrl-C (sent to the whole process
group) is ignored in them, and the caller's interrupt ends them; each worker
also asks the kernel to kill it when the caller dies (Linux), so a caller
killed outright leaves no orphans. A worker that raises sends its exception
back, and the caller raises it. Where fork is missing (Windows), or for one
worker or one item, the map runs in the caller, as it is.

``on_item`` (optional) is called in the caller after each item is done, in
the order items finish — for a progress display; it sees no results (a worker
sends a tick on its pipe after each item, its results once at the end).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import signal
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, wait

_PR_SET_PDEATHSIG = 1


def fork_map(fn: Callable, items: Sequence, workers: int, chunk_start: Callable | None = None,
             on_item: Callable[[], None] | None = None) -> list:
    """``[fn(x) for x in items]`` on ``workers`` processes, in order (see the module docstring)."""
    workers = min(workers, len(items))
    tick = on_item or (lambda: None)
    if workers <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        out = []
        for x in items:
            out.append(fn(x))
            tick()
        return out
    context = multiprocessing.get_context("fork")
    started = []
    try:
        for k in range(workers):
            theirs, ours = context.Pipe(duplex=False)
            process = context.Process(target=_worker, args=(k, workers, fn, items, chunk_start, ours, on_item is not None), daemon=True,
                                      name=f"fork_map-{k}")
            process.start()
            ours.close()  # the worker's end: in the worker only, so that its death closes the pipe here
            started.append((process, theirs))
        chunks = _collect([conn for _, conn in started], tick)
    finally:
        for process, conn in started:
            if process.is_alive():
                process.terminate()
            process.join()
            conn.close()
    out = [None] * len(items)
    for k, results in enumerate(chunks):
        out[k::workers] = results
    return out


def _collect(conns: list[Connection], tick: Callable[[], None]) -> list[list]:
    """Each worker's results, by chunk number (as they arrive, so that no worker waits on a full pipe)."""
    chunks: list = [None] * len(conns)
    waiting = dict(enumerate(conns))
    while waiting:
        for conn in wait(list(waiting.values())):
            k = next(i for i, c in waiting.items() if c is conn)
            try:
                ok, value = conn.recv()
            except EOFError:
                raise RuntimeError(f"fork_map: worker {k} died without a result") from None
            if ok is None:  # one item done
                tick()
                continue
            if not ok:
                raise value
            chunks[k] = value
            del waiting[k]
    return chunks


def _worker(k: int, workers: int, fn: Callable, items: Sequence, chunk_start: Callable | None, conn: Connection,
            ticks: bool) -> None:
    _leave_signals_to_the_caller()
    try:
        if chunk_start is not None:
            chunk_start()
        out = []
        for x in items[k::workers]:
            out.append(fn(x))
            if ticks:
                conn.send((None, None))
        result = (True, out)
    except BaseException as err:  # noqa: BLE001 (sent to the caller, who raises it)
        result = (False, err)
    try:
        conn.send(result)
    except Exception as err:  # the exception (or a result) that cannot be pickled: say so instead
        conn.send((False, RuntimeError(f"fork_map: worker {k} could not send its result ({type(err).__name__}: {err})")))
    finally:
        conn.close()


def _leave_signals_to_the_caller() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the caller's clean-up is all there is
        pass

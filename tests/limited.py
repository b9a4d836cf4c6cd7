"""A `cell` that runs commands under a memory and a time limit, for tests that drive hostile values at it.

Run as a child process: ``python tests/limited.py MEMORY_BYTES SECONDS``. It limits its own address space
(``resource.setrlimit(RLIMIT_AS)``: an allocation beyond it is a MemoryError, which `cell` would report as an
internal error, exit 3), imports `cell` once, then reads one JSON request per line on stdin —
``{"argv": [...], "cwd": "..."}`` — and answers each with one JSON line: the exit code, stdout, stderr and the
wall seconds. A command that spends more than SECONDS of CPU time (user + system, this process's: ``ITIMER_PROF``)
is stopped by an alarm and answered with ``"code": "hang"`` — CPU time, not wall time, so that a busy machine (the
same work taking twice the wall time) never turns a slow command into a "hang". A hang that burns no CPU (a wait
on a socket) is caught by the caller's bound on the answer's wall time. Many commands share one process, so that a
property test can afford the ~2 s `cell` takes to import.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import signal
import sys
import time


class Hang(BaseException):
    """The alarm: a command ran past its CPU time (a BaseException, so that no `except Exception` stops it)."""


def _alarm(signum, frame):
    raise Hang


def main() -> None:
    memory, seconds = int(sys.argv[1]), float(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    signal.signal(signal.SIGPROF, _alarm)
    from cell.cli import main as cell  # the imports once, under the limit too

    answers = sys.stdout
    for line in sys.stdin:
        request = json.loads(line)
        out, err = io.StringIO(), io.StringIO()
        os.chdir(request["cwd"])
        started, cpu = time.monotonic(), time.process_time()
        signal.setitimer(signal.ITIMER_PROF, seconds)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = cell(request["argv"])
                except SystemExit as e:
                    code = e.code
        except Hang:
            code = "hang"
        finally:
            signal.setitimer(signal.ITIMER_PROF, 0)
        answers.write(json.dumps({"code": code, "out": out.getvalue()[-20000:], "err": err.getvalue()[-20000:],
                                  "seconds": time.monotonic() - started,
                                  "cpu_s": time.process_time() - cpu}) + "\n")
        answers.flush()


if __name__ == "__main__":
    main()

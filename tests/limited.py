"""A `cell` that runs commands under a memory and a time limit, for tests that drive hostile values at it.

Run as a child process: ``python tests/limited.py MEMORY_BYTES SECONDS``. It limits its own address space
(``resource.setrlimit(RLIMIT_AS)``: an allocation beyond it is a MemoryError, which `cell` would report as an
internal error, exit 3), imports `cell` once, then reads one JSON request per line on stdin —
``{"argv": [...], "cwd": "..."}`` — and answers each with one JSON line: the exit code, stdout, stderr and the
wall seconds. A command still running after SECONDS is stopped by an alarm and answered with ``"code": "hang"``.
Many commands share one process, so that a property test can afford the ~2 s `cell` takes to import.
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
    """The alarm: a command ran past its time (a BaseException, so that no `except Exception` stops it)."""


def _alarm(signum, frame):
    raise Hang


def main() -> None:
    memory, seconds = int(sys.argv[1]), float(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    signal.signal(signal.SIGALRM, _alarm)
    from cell.cli import main as cell  # the imports once, under the limit too

    answers = sys.stdout
    for line in sys.stdin:
        request = json.loads(line)
        out, err = io.StringIO(), io.StringIO()
        os.chdir(request["cwd"])
        started = time.monotonic()
        signal.setitimer(signal.ITIMER_REAL, seconds)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = cell(request["argv"])
                except SystemExit as e:
                    code = e.code
        except Hang:
            code = "hang"
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        answers.write(json.dumps({"code": code, "out": out.getvalue()[-20000:], "err": err.getvalue()[-20000:],
                                  "seconds": time.monotonic() - started}) + "\n")
        answers.flush()


if __name__ == "__main__":
    main()

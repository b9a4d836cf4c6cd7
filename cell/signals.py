"""Ctrl-C and SIGTERM at any moment of a `cell` process: one line and exit 130; never a traceback, never swallowed.

The entry point (:mod:`cell.__main__`) calls :func:`install` first thing, before anything heavy is imported, and
:func:`done` once the command's result is known. In between, what a signal does depends on what is open:

- **Nothing to finish** (the imports, reading files, compiling, printing): one line on stderr and exit 130 at
  once, from the handler itself. Nothing is left behind: no file is open, and the compiler's forked workers die
  with their parent (``PR_SET_PDEATHSIG``).
- **Inside** :func:`finishing` (a log or a results file open, a cluster up): ``KeyboardInterrupt``, so that the
  command finishes what it opened (the log's summary, the results so far) and then exits 130 — never inside a
  :func:`protected` stretch (a log record, a library call that must not be cut), where it waits for the
  stretch's end. A second signal while the first is being handled ends the process at once.
- **After** :func:`done`: the process exits at once, silently, with the result it has. Once the last exit hook
  has run, the signals are ignored for the interpreter's last microseconds: its finalization would restore the
  default handlers, and a SIGTERM there ended a finished run with -15 instead of its result.

Imports are protected stretches too (``builtins.__import__`` is wrapped while installed): trimesh imports its
optional dependencies inside ``try: ... except BaseException``, so a ``KeyboardInterrupt`` raised while it
imports is caught there and the import — and the run — goes on (``python -c "import trimesh"`` survives a
SIGINT 0.3 s in). A signal during an import is delivered when the outermost import returns.

Without :func:`install` (``cell`` used as a library, or ``cli.main`` called in a test), :func:`finishing`
installs the raising handlers for its own extent and restores the previous ones after it, as
``cell.log.interrupts_between_records`` always did.

This module imports nothing of ``cell`` and nothing outside the standard library: it must be cheap to import first.
"""

from __future__ import annotations

import atexit
import builtins
import os
import signal
import threading
from contextlib import contextmanager

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a process Ctrl-C ended
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State:
    installed = False  # install() ran in this process: the handlers are ours until it exits
    received: int | None = None  # the first signal that arrived
    count = 0  # signals that arrived (a second one while the first is handled ends the process)
    finishing = 0  # depth of finishing(): > 0 raises KeyboardInterrupt instead of exiting
    protected = 0  # depth of protected() in the main thread: the signal waits for its end
    pending = False  # a signal arrived inside a protected stretch and waits for its end
    result: int | None = None  # the command's exit code, once known: a later signal exits with it
    stderr: int = 2  # stderr as it was at install(): fd 2 itself may be /dev/null for a moment (pybullet's banner)


_s = _State()
_MAIN = threading.main_thread().ident
_import = builtins.__import__


def install() -> None:
    """Take over SIGINT and SIGTERM for the rest of the process (main thread; called once, first, by the entry)."""
    if threading.get_ident() != _MAIN or _s.installed:
        return
    for sig in SIGNALS:
        signal.signal(sig, _on_signal)
    builtins.__import__ = _protected_import
    os.register_at_fork(after_in_child=_forget_in_child)
    try:
        _s.stderr = os.dup(2)  # (not inherited by subprocesses: PEP 446)
    except OSError:  # no stderr at all: the exit code says it
        pass
    atexit.register(_at_the_very_end)  # registered first, so it runs last of the exit hooks
    _s.installed = True
    if hasattr(signal, "pthread_sigmask"):  # a parent that blocked them until now (to hand them over): delivered here
        signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)


def done(code: int) -> None:
    """The command's exit code is known: a signal from now on ends the process at once with it."""
    _s.result = code


def received() -> int | None:
    """The first SIGINT or SIGTERM that arrived in this process (None: none did)."""
    return _s.received


def signal_name(signum: int | None) -> str:
    return signal.Signals(signum).name if signum else "a signal"


@contextmanager
def finishing():
    """A stretch with something to finish: a signal raises KeyboardInterrupt here (outside protected stretches)."""
    if threading.get_ident() != _MAIN:
        yield
        return
    previous = None if _s.installed else {sig: signal.signal(sig, _on_signal) for sig in SIGNALS}
    _s.finishing += 1
    try:
        yield
    finally:
        _s.finishing -= 1
        if previous is not None:
            for sig, handler in previous.items():
                signal.signal(sig, handler)


@contextmanager
def protected():
    """A stretch no signal may cut (main thread; elsewhere a no-op): one arriving is delivered at its end."""
    if threading.get_ident() != _MAIN:
        yield
        return
    _s.protected += 1
    try:
        yield
    finally:
        _s.protected -= 1
        if _s.protected == 0 and _s.pending:
            _deliver()


def _on_signal(signum, frame) -> None:
    if _s.received is None:
        _s.received = signum
    _s.count += 1
    if _s.result is not None and _s.installed:
        os._exit(_s.result)
    if _s.installed and not _s.finishing:
        _exit_now(f"cell: interrupted ({signal_name(signum)})")
    if _s.count > 1 and _s.installed:
        _exit_now(f"cell: interrupted again ({signal_name(signum)}): stopping at once")
    if _s.protected:
        _s.pending = True
        return
    raise KeyboardInterrupt


def _deliver() -> None:
    _s.pending = False
    if _s.result is not None and _s.installed:
        os._exit(_s.result)
    if _s.installed and not _s.finishing:
        _exit_now(f"cell: interrupted ({signal_name(_s.received)})")
    raise KeyboardInterrupt


def _exit_now(line: str) -> None:
    """One line on stderr and exit 130, from wherever the signal came (nothing may catch this)."""
    try:
        os.write(_s.stderr, (line + "\n").encode("ascii", "backslashreplace"))
    except OSError:
        pass
    os._exit(EXIT_INTERRUPTED)


def _protected_import(name, globals=None, locals=None, fromlist=(), level=0):
    if threading.get_ident() != _MAIN:
        return _import(name, globals, locals, fromlist, level)
    _s.protected += 1
    try:
        return _import(name, globals, locals, fromlist, level)
    finally:
        _s.protected -= 1
        if _s.protected == 0 and _s.pending:
            _deliver()


def _at_the_very_end() -> None:
    """The exit hooks have run: nothing is left to stop, and the interpreter's finalization is about to put the
    default handlers back (a signal then would end the process by the signal, not with its result): ignore them."""
    if _s.installed and threading.get_ident() == _MAIN:
        for sig in SIGNALS:
            signal.signal(sig, signal.SIG_IGN)


def _forget_in_child() -> None:
    """A forked child (the compiler's workers) leaves Ctrl-C to its parent, which ends it; SIGTERM ends it."""
    global _MAIN
    _MAIN = threading.get_ident()
    _s.installed, _s.finishing, _s.protected, _s.pending, _s.count, _s.received = False, 0, 0, False, 0, None
    builtins.__import__ = _import
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)

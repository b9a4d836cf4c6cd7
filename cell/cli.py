"""The command line. Thin by design: ``main()`` parses, a command module works.

Exit codes: 0 success; 1 the job ran but failed (a goal out of reach, a throw
that missed), or the machine refused a write (a full disk: the output says how
far it got); 2 bad input, as one line ``file:line:col: field: what is wrong``;
3 an internal error (a bug), one line unless CELL_DEBUG is set; 130 interrupted
(Ctrl-C or SIGTERM, see :mod:`cell.signals`; the process's entry is
:mod:`cell.__main__`, which takes the signals over before anything is imported).

Whatever is printed reaches the terminal: characters its encoding lacks are
written in ASCII (``φ`` as ``phi``, ``°`` as ``deg``), control characters from
files are escaped.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
import warnings

from .commands.common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERNAL, EXIT_INTERRUPTED
from .terminal import printable, use_what_the_terminal_encodes

COMMANDS = ("plan", "throw", "validate", "schema", "compile", "run", "inspect", "report", "sweep")  # cell.commands.<name>


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse takes "-1e6" and "-inf" for options (it knows only -4 and -0.5): they are values here
        self._negative_number_matcher = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|nan)$", re.I)

    def error(self, message: str):  # one line, no usage dump
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The command line's parser; for an ``argv`` whose first word names a command, that command's alone.

    Only `cell --help` and a word that names no command need every command's parser (the list of commands): for
    `cell validate ...` the others' modules and parsers are ~10 ms of nothing. A command's parser, its options and
    its errors are the same either way (each command has its own parser; the top level has no options but -h)."""
    import importlib

    parser = _Parser(prog="cell", description="Throwing manipulation with a one-joint arm.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True
    for name in (argv[0],) if argv and argv[0] in COMMANDS else COMMANDS:
        importlib.import_module(f"{__package__}.commands.{name}").add_parser(sub)
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line on stderr (Python's default adds the source line); a cell file's warning as it is."""
    from .task.files.errors import CellWarning

    if issubclass(category, CellWarning):
        _error_lines(str(message))
    else:
        _error_lines(f"cell: warning: {category.__name__}: {message} ({os.path.basename(filename)}:{lineno})")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    use_what_the_terminal_encodes()
    for i, arg in enumerate(argv, 1):  # only an in-process caller can pass one; no file name holds it
        if "\0" in arg:
            print(f"cell: error: argument {i} holds a NUL character", file=sys.stderr)
            return EXIT_BAD_INPUT
    try:
        args = build_parser(argv).parse_args(argv)
    except SystemExit as done:  # --help, or a bad argument (its line is printed)
        code = done.code if isinstance(done.code, int) else EXIT_BAD_INPUT
        return _output_written(code)
    with warnings.catch_warnings(), _one_blas_thread():
        warnings.showwarning = _one_line_warning
        if getattr(args, "strict", False):
            from .task.files.errors import CellWarning

            warnings.simplefilter("error", CellWarning)
        code = _run(args)
    return _output_written(code)


def _one_blas_thread():
    """One BLAS thread for the command (and, in a fresh process, no pydantic plugins) (:mod:`cell.blas`). In a fresh process no BLAS is loaded yet, and
    threadpoolctl limits only the libraries loaded when it is called: there OpenBLAS is told by its variable, which
    numpy's and scipy's read as they load (a value the user set is kept); a caller that has numpy already gets
    :func:`cell.blas.one_blas_thread`."""
    if "numpy" not in sys.modules:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        # and no pydantic plugins: looking for them reads every installed package's entry points (~20 ms of a
        # `cell validate`), and cell's file models are not a plugin's business (a value the user set is kept)
        os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
        _no_pydantic_plugin_loader()
        return contextlib.nullcontext()
    from .blas import one_blas_thread

    return one_blas_thread()


def _no_pydantic_plugin_loader() -> None:
    """With pydantic's plugins off, its plugin loader in place of pydantic's own, which imports importlib.metadata
    (~20 ms of a `cell validate`: email, zipfile, csv) only to find entry points it will not read.

    pydantic asks ``pydantic.plugin._loader.get_plugins()`` once per model; with PYDANTIC_DISABLE_PLUGINS at
    ``__all__``, ``1`` or ``true`` that returns no plugins without reading anything (pydantic 2's
    ``plugin/_loader.py``), which is what this one does. Any other value (a list of plugins to leave out, set by
    the user) gets pydantic's own loader; so does a process where pydantic is imported already. Should pydantic
    move its loader, this is never asked and pydantic's own runs (tests/test_startup.py then says so)."""
    if os.environ.get("PYDANTIC_DISABLE_PLUGINS") not in ("__all__", "1", "true"):
        return
    if any(m == "pydantic" or m.startswith("pydantic.") for m in sys.modules):
        return
    import types

    name = "pydantic.plugin._loader"
    loader = types.ModuleType(name, "pydantic's plugin loader with every plugin off (cell.cli)")
    loader.get_plugins = lambda: ()

    def anything_else(attr: str):
        # a pydantic asking its loader for more than get_plugins gets pydantic's own loader: never an ImportError
        # (not for the import system's own questions, such as whether it is a package: ``__path__``)
        if attr.startswith("__"):
            raise AttributeError(attr)
        if sys.modules.get(name) is loader:
            del sys.modules[name]
        import importlib

        return getattr(importlib.import_module(name), attr)

    loader.__getattr__ = anything_else
    sys.modules[name] = loader


def _run(args) -> int:
    from .output_files import OutputExistsError, write_failure
    from .signals import received, signal_name
    from .task.files.errors import CellInputError, CellWarning

    try:
        return args.run(args)
    except (CellInputError, CellWarning, OutputExistsError) as err:
        _error_lines(str(err))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        _error_lines(f"cell: interrupted ({signal_name(received())})")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # `cell ... | head`: the reader left; not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as err:  # a file that cannot be made or written (a bad path, a full disk)
        if write_failure(err) and err.filename is None:  # print() to a full disk or /dev/full
            return _stdout_failed(err, EXIT_FAILED)
        if err.filename is None:
            return _internal(err)
        _error_lines(f"{err.filename}: {err.strerror or err}")
        return EXIT_FAILED if write_failure(err) else EXIT_BAD_INPUT  # the machine refused it, or a bad name
    except Exception as err:  # a bug, not bad input: still one line, unless asked for more
        if received():  # what a signal left behind (a worker it ended, a connection it cut): an interrupt
            _error_lines(f"cell: interrupted ({signal_name(received())})")
            return EXIT_INTERRUPTED
        return _internal(err)


def _error_lines(text: str) -> None:
    """Lines on stderr, each escaped (a file's control characters never reach the terminal)."""
    try:
        print("\n".join(printable(line) for line in text.split("\n")), file=sys.stderr, flush=True)
    except (OSError, ValueError):  # stderr itself is gone: the exit code says it
        pass


def _output_written(code: int) -> int:
    """``code``, once stdout reached its file; a write the machine refused (a full disk, /dev/full): one line, exit 1."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except OSError as err:
        return _stdout_failed(err, code if code in (EXIT_BAD_INPUT, EXIT_INTERRUPTED) else max(code, EXIT_FAILED))
    return code


def _stdout_failed(err: OSError, code: int) -> int:
    """stdout's file refused a write: one line on stderr, the rest of stdout to /dev/null (so exit says no more)."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    _error_lines(f"cell: cannot write to standard output ({err.strerror or err}): the output is cut short")
    return code


def _internal(err: Exception) -> int:
    if os.environ.get("CELL_DEBUG"):
        raise err
    text = " ".join(str(err).split())  # one line, whatever the exception's message holds
    _error_lines(f"cell: internal error: {type(err).__name__}: {text} (set CELL_DEBUG=1 for the traceback)")
    return EXIT_INTERNAL


if __name__ == "__main__":  # `python -m cell.cli`: as `python -m cell` (which takes the signals over sooner)
    from .signals import done, install

    install()
    done(exit_code := main())
    sys.exit(exit_code)

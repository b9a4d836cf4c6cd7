"""The command line. Thin by design: ``main()`` parses, a command module works.

Exit codes: 0 success; 1 the job ran but failed (a goal out of reach, a throw
that missed); 2 bad input, as one line ``file:line:col: field: what is
wrong``; 3 an internal error (a bug), one line unless CELL_DEBUG is set.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import warnings

from .commands import compile, inspect, plan, report, run, schema, sweep, throw, validate
from .commands.common import EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED

COMMANDS = (plan, throw, validate, schema, compile, run, inspect, report, sweep)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse takes "-1e6" and "-inf" for options (it knows only -4 and -0.5): they are values here
        self._negative_number_matcher = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|nan)$", re.I)

    def error(self, message: str):  # one line, no usage dump
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cell", description="Throwing manipulation with a one-joint arm.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line on stderr (Python's default adds the source line)."""
    print(f"cell: warning: {category.__name__}: {message} ({os.path.basename(filename)}:{lineno})", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    for i, arg in enumerate(argv, 1):  # only an in-process caller can pass one; no file name holds it
        if "\0" in arg:
            print(f"cell: error: argument {i} holds a NUL character", file=sys.stderr)
            return EXIT_BAD_INPUT
    args = build_parser().parse_args(argv)
    from .blas import one_blas_thread

    with warnings.catch_warnings(), one_blas_thread():
        warnings.showwarning = _one_line_warning
        return _run(args)


def _run(args) -> int:
    from .task.files.errors import CellInputError

    try:
        return args.run(args)
    except CellInputError as err:
        print(str(err), file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("cell: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # `cell ... | head`: the reader left; not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as err:  # a file the user named that cannot be made or written (a bad path, a full disk)
        if err.filename is None:
            return _internal(err)
        print(f"{err.filename}: {err.strerror or err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as err:  # a bug, not bad input: still one line, unless asked for more
        return _internal(err)


def _internal(err: Exception) -> int:
    if os.environ.get("CELL_DEBUG"):
        raise err
    text = " ".join(str(err).split())  # one line, whatever the exception's message holds
    print(f"cell: internal error: {type(err).__name__}: {text} (set CELL_DEBUG=1 for the traceback)", file=sys.stderr)
    return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())

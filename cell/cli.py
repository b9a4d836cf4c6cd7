"""The command line. Thin by design: ``main()`` parses, a command module works.

Exit codes: 0 success; 1 the job ran but failed (a goal out of reach, a throw
that missed); 2 bad input, as one line ``file:line:col: field: what is
wrong``; 3 an internal error (a bug), one line unless CELL_DEBUG is set.
"""

from __future__ import annotations

import argparse
import os
import sys

from .commands import compile, inspect, plan, report, run, schema, sweep, throw, validate
from .commands.common import EXIT_BAD_INPUT, EXIT_INTERNAL

COMMANDS = (plan, throw, validate, schema, compile, run, inspect, report, sweep)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cell", description="Throwing manipulation with a one-joint arm.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from .task.errors import CellInputError

    try:
        return args.run(args)
    except CellInputError as err:
        print(str(err), file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("cell: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `cell ... | head`: the reader left; not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as err:  # a bug, not bad input: still one line, unless asked for more
        if os.environ.get("CELL_DEBUG"):
            raise
        print(f"cell: internal error: {type(err).__name__}: {err} (set CELL_DEBUG=1 for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())

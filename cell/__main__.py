"""`python -m cell ...` is `cell ...` (the console script's entry too): signals first, then the command line.

:func:`cell.signals.install` runs before anything else is imported, so that a Ctrl-C or SIGTERM at any moment —
the imports included — ends the process with one line and exit 130 (see :mod:`cell.signals`).
"""

import sys


def main() -> int:
    from . import signals

    signals.install()
    from .cli import main as command_line

    code = command_line()
    signals.done(code)
    return code


if __name__ == "__main__":
    sys.exit(main())

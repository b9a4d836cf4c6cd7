"""What every subcommand shares: exit codes, argument types, loading the cell."""

from __future__ import annotations

import argparse
import math

from ..limits import MAX_ARGUMENT, MAX_SEED

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a process Ctrl-C ended
FILE_KINDS = ("part", "layout", "job", "ranges")  # = cell.task.validate.KINDS, without importing the schemas


def finite_float(text: str) -> float:
    """A real number of at most MAX_ARGUMENT in magnitude (argparse prints the message, exit 2)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {_shown(text)}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {_shown(text)}")
    if abs(value) > MAX_ARGUMENT:
        raise argparse.ArgumentTypeError(f"out of range: at most {MAX_ARGUMENT:.0e} in magnitude (got {_shown(text)})")
    return value


def whole(text: str, low: int, high: int) -> int:
    """A whole number in [low, high]."""
    try:
        value = int(text)
    except ValueError:  # also digit strings beyond Python's 4300-digit conversion limit
        raise argparse.ArgumentTypeError(f"not an integer: {_shown(text)}") from None
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f"must be from {low} to {high} (got {_shown(text)})")
    return value


def positive_int(text: str) -> int:
    return whole(text, 1, MAX_SEED)


def at_most(high: int):
    """The argparse type of a count from 1 to ``high``."""
    def count(text: str) -> int:
        return whole(text, 1, high)

    count.__name__ = "count"  # argparse names the type in its messages
    return count


def seed(text: str) -> int:
    """A seed of numpy's generators: 0 .. MAX_SEED."""
    return whole(text, 0, MAX_SEED)


def _shown(text: str) -> str:
    return repr(text) if len(text) <= 40 else repr(text[:30]) + f"... ({len(text)} characters)"


def add_strict(p: argparse.ArgumentParser) -> None:
    """--strict: a warning about a file (a value valid but implausible for its cell) is an error (exit 2)."""
    p.add_argument("--strict", action="store_true",
                   help="treat warnings about the files (values valid but implausible for the cell) as errors")


def add_cell_arguments(p: argparse.ArgumentParser) -> None:
    """--cell, --part, --pose: which workcell and part (defaults: the paper's)."""
    p.add_argument("--cell", metavar="FILE", help="layout YAML (default: layouts/paper_cell.yaml)")
    p.add_argument("--part", metavar="FILE", help="part YAML (default: parts/block.yaml)")
    p.add_argument("--pose", metavar="NAME", help="resting pose of the part on the arm (default: its first)")
    add_strict(p)


def load_cell(args):
    """(layout spec, part spec, ThrowModel) from --cell/--part/--pose; raises CellInputError."""
    from ..task import DEFAULT_LAYOUT, DEFAULT_PART, load_layout, load_part, throw_model
    from ..task.files.plausibility import warn_part_on_arm

    layout = load_layout(args.cell or DEFAULT_LAYOUT)
    part = load_part(args.part or DEFAULT_PART)
    warn_part_on_arm(layout, part)
    return layout, part, throw_model(layout, part, args.pose)


def read_log(read, path):
    """``read(path)`` for a run log; raises CellInputError (exit 2) when it is missing, unreadable or not a log.

    ``read`` may raise :class:`~cell.log.read.LogError` itself for messages that are not what ``cell run`` writes.
    """
    from ..log.read import LogError
    from ..task.files.errors import CellInputError

    try:
        return read(path)
    except FileNotFoundError:
        raise CellInputError(f"{path}: file not found") from None
    except LogError as e:
        raise CellInputError(f"{path}: {e}") from None
    except OSError as e:
        raise CellInputError(f"{path}: cannot read the file ({e.strerror or e})") from None

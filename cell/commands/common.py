"""What every subcommand shares: exit codes, argument types, loading the cell."""

from __future__ import annotations

import argparse
import math

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1 (got {value})")
    return value


def add_cell_arguments(p: argparse.ArgumentParser) -> None:
    """--cell, --part, --pose: which workcell and part (defaults: the paper's)."""
    p.add_argument("--cell", metavar="FILE", help="layout YAML (default: layouts/paper_cell.yaml)")
    p.add_argument("--part", metavar="FILE", help="part YAML (default: parts/block.yaml)")
    p.add_argument("--pose", metavar="NAME", help="resting pose of the part on the arm (default: its first)")


def load_cell(args):
    """(layout spec, part spec, ThrowModel) from --cell/--part/--pose; raises CellInputError."""
    from ..task.load import DEFAULT_LAYOUT, DEFAULT_PART, load_layout, load_part, throw_model

    layout = load_layout(args.cell or DEFAULT_LAYOUT)
    part = load_part(args.part or DEFAULT_PART)
    return layout, part, throw_model(layout, part, args.pose)


def read_log(read, path):
    """``read(path)`` for a run log; raises CellInputError (exit 2) when it is missing or unreadable."""
    from mcap.exceptions import McapError

    from ..task.errors import CellInputError

    try:
        return read(path)
    except FileNotFoundError:
        raise CellInputError(f"{path}: file not found") from None
    except (McapError, OSError, ValueError) as e:
        raise CellInputError(f"{path}: not a readable MCAP log ({type(e).__name__}: {e})") from None

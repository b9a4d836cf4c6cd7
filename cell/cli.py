"""The command line: ``cell plan`` (more commands arrive with the task layer).

Thin by design: ``main()`` parses, the library does the work. Bad input is a
one-line message and exit 2; a goal out of reach is exit 1; success exit 0;
an internal error (a bug) is one line and exit 3.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1 (got {value})")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cell", description="Throwing manipulation with a one-joint arm.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True
    p = sub.add_parser("plan", help="plan one throw to a goal with the nominal model")
    p.add_argument(
        "--goal", nargs=4, type=_finite_float, metavar=("X", "Y", "PHI_DEG", "YDOT"), required=True,
        help="goal of the part's centre of mass: x, y [m], orientation φ [deg], vertical velocity ẏ [m/s]",
    )
    p.add_argument("--cell", metavar="FILE", help="layout YAML (default: layouts/paper_cell.yaml)")
    p.add_argument("--part", metavar="FILE", help="part YAML (default: parts/block.yaml)")
    p.add_argument("--pose", metavar="NAME", help="resting pose of the part on the arm (default: its first)")
    p.add_argument("--method", choices=["sqp"], default="sqp", help="planner (default: sqp)")
    p.add_argument("--objective", choices=["maxmin", "paper"], default="maxmin",
                   help="maxmin: largest smallest normalised margin (default); paper: ½dᵀWd as in eq (22)")
    p.add_argument("--starts", type=_positive_int, default=16, help="random starts per release (default 16)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units, radians)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return _plan(args)
    except KeyboardInterrupt:
        print("cell: interrupted", file=sys.stderr)
        return 130
    except Exception as err:  # a bug, not bad input: still one line, unless asked for more
        if os.environ.get("CELL_DEBUG"):
            raise
        print(f"cell: internal error: {type(err).__name__}: {err} (set CELL_DEBUG=1 for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


def _plan(args) -> int:
    import numpy as np

    from .plan import NLPOptions, SQPOptions, plan_sqp
    from .plan.report import format_summary, plan_to_dict
    from .task.load import DEFAULT_LAYOUT, DEFAULT_PART, CellInputError, load_layout, load_part, throw_model

    try:
        layout = load_layout(args.cell or DEFAULT_LAYOUT)
        part = load_part(args.part or DEFAULT_PART)
        model = throw_model(layout, part, args.pose)
    except CellInputError as err:
        print(str(err), file=sys.stderr)
        return EXIT_BAD_INPUT
    x, y, phi_deg, ydot = args.goal
    goal = np.array([x, y, np.radians(phi_deg), ydot])
    options = SQPOptions(nlp=NLPOptions(objective=args.objective), starts=args.starts, seed=args.seed)
    result = plan_sqp(model, goal, options)
    if args.json:
        print(json.dumps(plan_to_dict(result, model), allow_nan=False))
    else:
        print(format_summary(result, model))
    if not result.feasible:
        if args.json:
            print(f"cell plan: {result.status.value}: {result.reason}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())

"""`cell plan`: one throw planned with the nominal model, or the ẏ windows of a goal."""

from __future__ import annotations

import json
import sys

from ..limits import MAX_STARTS
from .common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, add_cell_arguments, at_most, finite_float, load_cell, seed


def add_parser(sub) -> None:
    p = sub.add_parser("plan", help="plan one throw to a goal with the nominal model")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument(
        "--goal", nargs=4, type=finite_float, metavar=("X", "Y", "PHI_DEG", "YDOT"),
        help="goal of the part's centre of mass: x, y [m], orientation φ [deg], vertical velocity ẏ [m/s]",
    )
    what.add_argument(
        "--ydot-window", nargs=3, type=finite_float, metavar=("X", "Y", "PHI_DEG"),
        help="print the interval(s) of ẏ [m/s] at the goal (x, y [m], φ [deg]) for which a feasible throw exists",
    )
    add_cell_arguments(p)
    p.add_argument("--method", choices=["convex", "sqp"], default="convex",
                   help="convex: phase-plane program, certified (default); sqp: the paper's B-spline SQP")
    p.add_argument("--objective", choices=["maxmin", "paper"], default="maxmin",
                   help="maxmin: largest smallest normalised margin (default); paper: ½dᵀWd as in eq (22), sqp only")
    p.add_argument("--starts", type=at_most(MAX_STARTS), default=16, help=f"random starts per release, sqp (default 16, at most {MAX_STARTS})")
    p.add_argument("--seed", type=seed, default=0, help="seed of the random starts, sqp (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units, radians)")
    p.set_defaults(run=run)


def run(args) -> int:
    import numpy as np

    from ..plan import ConvexOptions, NLPOptions, SQPOptions, plan_convex, plan_sqp, ydot_windows
    from ..plan.output import format_summary, format_windows, plan_to_dict, windows_to_dict

    if args.method == "convex" and args.objective != "maxmin":
        print("cell plan: error: --objective paper needs --method sqp (the convex planner maximises maxmin)", file=sys.stderr)
        return EXIT_BAD_INPUT
    _, _, model = load_cell(args)
    if args.ydot_window is not None:
        x, y, phi_deg = args.ydot_window
        windows = ydot_windows(model, x, y, np.radians(phi_deg))
        print(json.dumps(windows_to_dict(windows), allow_nan=False) if args.json else format_windows(windows))
        return EXIT_OK if windows.windows else EXIT_FAILED
    x, y, phi_deg, ydot = args.goal
    goal = np.array([x, y, np.radians(phi_deg), ydot])
    if args.method == "convex":
        result = plan_convex(model, goal, ConvexOptions())
    else:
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

"""`cell plan`: one throw planned with the nominal model."""

from __future__ import annotations

import json
import sys

import numpy as np

from .common import EXIT_FAILED, EXIT_OK, add_cell_arguments, finite_float, load_cell, positive_int


def add_parser(sub) -> None:
    p = sub.add_parser("plan", help="plan one throw to a goal with the nominal model")
    p.add_argument(
        "--goal", nargs=4, type=finite_float, metavar=("X", "Y", "PHI_DEG", "YDOT"), required=True,
        help="goal of the part's centre of mass: x, y [m], orientation φ [deg], vertical velocity ẏ [m/s]",
    )
    add_cell_arguments(p)
    p.add_argument("--method", choices=["sqp"], default="sqp", help="planner (default: sqp)")
    p.add_argument("--objective", choices=["maxmin", "paper"], default="maxmin",
                   help="maxmin: largest smallest normalised margin (default); paper: ½dᵀWd as in eq (22)")
    p.add_argument("--starts", type=positive_int, default=16, help="random starts per release (default 16)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units, radians)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..plan import NLPOptions, SQPOptions, plan_sqp
    from ..plan.report import format_summary, plan_to_dict

    _, _, model = load_cell(args)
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

"""`cell throw`: learn one goal on the simulated plant with the virtual-goal method."""

from __future__ import annotations

import argparse
import json
import math
import time

from ..limits import MAX_TRIALS
from .common import EXIT_FAILED, EXIT_OK, add_cell_arguments, at_most, finite_float, load_cell, seed


def positive_float(text: str) -> float:
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0 (got {text})")
    return value


def add_parser(sub) -> None:
    p = sub.add_parser("throw", help="learn to throw to a goal on the simulated plant (virtual goal, eqs 26-27)")
    p.add_argument(
        "--goal", nargs=4, type=finite_float, metavar=("X", "Y", "PHI_DEG", "YDOT"), required=True,
        help="goal of the part's centre of mass: x, y [m], orientation φ [deg], vertical velocity ẏ [m/s]",
    )
    add_cell_arguments(p)
    p.add_argument("--trials", type=at_most(MAX_TRIALS), default=10, help=f"most throws, confirmations included (default 10, at most {MAX_TRIALS})")
    p.add_argument("--seed", type=seed, default=0, help="seed of the camera noise and frame drops (default 0)")
    p.add_argument(
        "--tolerance", nargs=3, type=positive_float, metavar=("POS_MM", "PHI_DEG", "YDOT_MPS"), default=(2.5, 0.1, 0.01),
        help="on target when the measured errors are under these (default: the paper's 2.5 mm, 0.1°, 0.01 m/s)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units, radians)")
    p.set_defaults(run=run)


def run(args) -> int:
    import numpy as np

    from ..learn import LearnOptions, TargetTolerance, learn
    from ..plan import plan
    from ..run.sim_thrower import SimThrower
    from ..sim.plant import Plant
    from ..sim.settings import part_body, plant_spec

    layout, part, model = load_cell(args)
    spec = plant_spec(layout)
    body = part_body(part, args.pose)
    x, y, phi_deg, ydot = args.goal
    goal = np.array([x, y, math.radians(phi_deg), ydot])
    started = time.perf_counter()
    with Plant(spec, body) as plant:
        thrower = SimThrower(plant, model, seed=args.seed)
        pos_mm, phi_deg_tol, ydot_tol = args.tolerance
        options = LearnOptions(max_trials=args.trials, tolerance=TargetTolerance(pos_mm * 1e-3, math.radians(phi_deg_tol), ydot_tol))
        result = learn(model, goal, thrower, lambda m, z: plan(m, z, seed=args.seed), options)
    wall = time.perf_counter() - started
    if args.json:
        print(json.dumps(run_to_dict(result, spec, wall), allow_nan=False))
    else:
        print(format_summary(result, wall))
    return EXIT_OK if result.converged else EXIT_FAILED




def run_to_dict(result, spec, wall_time_s: float) -> dict:
    """The learning run as the JSON object of `cell throw --json` (SI units, radians)."""
    from ..learn import error_dict, state_dict  # here: importing the learner costs a second at startup
    trials = []
    for t in result.trials:
        obs = t.observation
        release = t.plan.release
        trials.append({
            "trial": t.index,
            "virtual_goal": state_dict(t.virtual_goal),
            "measured": state_dict(obs.measured) if obs else None,
            "measured_std": state_dict(obs.measured_std) if obs and obs.ok else None,
            "true": state_dict(obs.true) if obs else None,
            "error_true": error_dict(t.error_true),
            "error_measured": error_dict(t.error_measured),
            "grasp": obs.grasp if obs else None,
            "plan_status": t.plan.status.value,
            "plan_reason": t.plan.reason,
            "release": None if release is None else {
                "theta": release.theta, "theta_dot": release.theta_dot, "radius": release.radius,
                "flight_time": release.flight_time, "time": release.time,
            },
            "note": t.note,
            "details": dict(obs.details) if obs else None,
        })
    tol = result.options.tolerance
    return {
        "converged": result.converged,
        "trials_to_tolerance": result.trials_to_tolerance,
        "reason": result.reason,
        "goal": state_dict(result.goal),
        "tolerance": {"position_mm": tol.position_m * 1e3, "phi_deg": math.degrees(tol.phi_rad), "ydot_mps": tol.ydot_mps},
        "gain": list(result.options.gain),
        "trials": trials,
        "plant": spec.mismatch(),
        "wall_time_s": wall_time_s,
    }


def format_summary(result, wall_time_s: float) -> str:
    """A table of the trials (true and measured errors) and the outcome."""
    lines = ["trial  plan     grasp     true error: pos [mm]  φ [°]    ẏ [m/s]   measured: pos [mm]  φ [°]    ẏ [m/s]   note"]
    for t in result.trials:
        obs = t.observation
        et, em = t.error_true, t.error_measured
        cells = [f"{t.index:5d}", f"{t.plan.status.value:8s}", f"{(obs.grasp if obs else '-'):9s}"]
        for e in (et, em):
            cells.append("      -        -        -    " if e is None else
                         f"{e.position_m * 1e3:15.3f} {math.degrees(e.phi_rad):8.4f} {e.ydot_mps:9.4f}")
        cells.append(t.note)
        lines.append("  ".join(cells))
    verdict = f"on target from trial {result.trials_to_tolerance}" if result.converged else "NOT on target"
    lines.append(f"{verdict}: {result.reason} ({len(result.trials)} trials, {wall_time_s:.1f} s)")
    return "\n".join(lines)

"""Record what the planner and the compiler give on the benchmark goals and the shipped jobs, as JSON.

Run with the ``cell`` to record (the code before issue 14, from a worktree of the base commit)::

    git worktree add ../i14-base base-before-wave1     # once, with its own venv
    ../i14-base/.venv/bin/python tools/record_agreement.py --goals > tests/data/base_agreement.json

(``--goals``: draw the benchmark goals as ``tools/bench_plan.py`` does — the paper's goal first, then
``flight_map`` of seeded random releases kept when ``plan_sqp`` finds a dense-feasible plan — and record
them; without it the goals are read from ``tests/data/base_agreement.json``). The file records, for every
goal, the convex plan (objective, release, certificate), the phase-plane optimum of every usable release
and the ẏ windows at its (x, y, φ); for every ``tasks/*.yaml`` the compile's JSON (``cell compile --json``
without its time). ``tests/test_agreement.py`` compares the current code with it; ``tools/bench_compile.py
--agreement`` prints the largest differences.

This script imports whichever ``cell`` the interpreter has installed (it does not put its own checkout
on the path), so the same file records the base and checks the new code.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "tests" / "data" / "base_agreement.json"
PAPER_GOAL = [0.0, 0.4, float(np.radians(150.0)), 0.0]
U_BOX = (np.array([0.0, 4.0, 0.15, 0.12]), np.array([0.9, 11.0, 0.29, 0.5]))  # as tools/bench_plan.py
JOBS = ("paper_throw", "sort_three", "assemble_ht")


def default_model():
    from cell.task import load_layout, load_part, throw_model

    return throw_model(load_layout(), load_part())


def draw_goals(model, n_goals: int = 20, seed: int = 0) -> list[list[float]]:
    """The goal suite of ``tools/bench_plan.py`` (its ``goal_suite``, default options)."""
    from cell.model import flight_map
    from cell.plan import NLPOptions, PlanStatus, SQPOptions, plan_sqp

    rng = np.random.default_rng(seed)
    opts = SQPOptions(nlp=NLPOptions(objective="maxmin"), starts=16, seed=seed)
    goals, tried = [], 0
    while len(goals) < n_goals and tried < 5 * n_goals:
        z = np.array(PAPER_GOAL) if tried == 0 else flight_map(rng.uniform(*U_BOX), model.d, model.gravity)
        tried += 1
        if not any(r.feasible for r in model.releases(z)):
            continue
        p = plan_sqp(model, z, opts)
        if p.status is PlanStatus.OPTIMAL and p.feasible:
            goals.append([float(v) for v in z])
    return goals


def plan_record(model, z) -> dict:
    """The convex plan of goal z and the phase-plane optimum (and certificate) of every usable release."""
    from cell.plan import plan_convex, reset_caches
    from cell.plan.convex import ConvexOptions, best_motion

    reset_caches()
    p = plan_convex(model, np.asarray(z, float), ConvexOptions())
    rel = p.release
    roots = []
    for r in model.releases(z):
        if r.feasible:
            search, cert = best_motion(model, r.u, ConvexOptions())
            roots.append({"u": [float(v) for v in r.u], "objective": float(search.solution.objective),
                          "smallest": float(search.solution.smallest), "upper_bound": float(cert.upper_bound),
                          "theta0": float(search.theta0),
                          "theta_turn": None if search.theta_turn is None else float(search.theta_turn)})
    return {"goal": [float(v) for v in z], "status": str(p.status.value), "objective": float(p.objective),
            "release": None if rel is None else [rel.theta, rel.theta_dot, rel.radius, rel.flight_time, rel.time],
            "upper_bound": None if p.certificate is None else float(p.certificate.upper_bound), "roots": roots}


def windows_record(model, z) -> dict:
    from cell.plan import reset_caches, ydot_windows

    reset_caches()
    w = ydot_windows(model, z[0], z[1], z[2])
    return {"goal": [float(v) for v in z[:3]], "windows": [list(map(float, v)) for v in w.windows],
            "grid": [float(v) for v in w.grid], "margin": [float(v) if np.isfinite(v) else None for v in w.margin]}


def job_record(name: str) -> dict:
    from cell.plan import reset_caches
    from cell.task import compile_job, load_job
    try:  # after issue 13
        from cell.task.compile.output import job_to_dict
    except ImportError:  # the base
        from cell.task.report import job_to_dict

    reset_caches()
    d = job_to_dict(compile_job(load_job(ROOT / "tasks" / f"{name}.yaml")))
    d.pop("compile_time_s")
    return d


def main(argv=None) -> int:
    from cell.blas import one_blas_thread

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", action="store_true", help="draw the benchmark goals (else read them from the record)")
    args = ap.parse_args(argv)
    with one_blas_thread():
        model = default_model()
        goals = draw_goals(model) if args.goals else json.loads(RECORD.read_text())["goals"]
        out = {"goals": goals,
               "plans": [plan_record(model, z) for z in goals],
               "windows": [windows_record(model, z) for z in goals],
               "jobs": {name: job_record(name) for name in JOBS}}
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())

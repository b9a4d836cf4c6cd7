"""Benchmark the plant and virtual-goal learning (issue 4).

Run: ``python tools/bench_sim.py [--section all|trial|scaling|suite|push|dt] [--goals 12] [--seed 0]
[--repeats 20] [--quick]`` (everything: ~1 min on 2 cores; ``--quick`` ~15 s).

What is measured
----------------
trial    one trial of the paper's throw on the default plant (its plan made once):
         wall time per trial (median of ``--repeats``, after one warm-up), steps,
         simulated seconds per wall second; and one full learning run of the
         paper's goal (``learn`` with the default planner, as ``cell throw`` runs
         it): wall time, how much of it is planning vs simulation, per-trial errors.
scaling  the same trial loop in 1 process and in 2 processes at once (each its own
         PyBullet client): trials per second in total, and the speed-up.
suite    a seeded suite of ``--goals`` reachable goals (``cell.learn.suite``; the
         paper's goal first), each learned on the default plant for 8 trials with 3
         confirmations, in 2 processes: the first trial's true error, the true and
         measured trials to tolerance (the first trial from which every later one is
         on target), their distribution, and wall time per run.
push     the plant with the part bearing on the outer stopper at release (plain plate
         μ = 0.5, outer clearance 0.1 mm): the spin the stopper takes, the true φ
         reached for virtual φ from 140° to 200° at the paper's (x, y, ẏ) — the goal's
         150° is out of reach — and what learning says about it.
dt       the paper's throw at time steps from 1/240 s to 1/8000 s: the true error of
         the first trial, the part's sink into the plate and the cost.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing as mp
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

PAPER_GOAL = np.array([0.0, 0.4, np.radians(150.0), 0.0])
TOL_TEXT = "2.5 mm, 0.1°, 0.01 m/s"


def _cell():
    from cell.task import load_layout, load_part, throw_model
    from cell.sim.settings import part_body, plant_spec

    layout, part = load_layout(), load_part()
    return throw_model(layout, part), plant_spec(layout), part_body(part)


def _paper_command(model):
    from cell.run.sim_thrower import command_from_plan
    from cell.plan import plan

    result = plan(model, PAPER_GOAL)
    return result, command_from_plan(result, model, result.release.flight_time + 0.005)


def _trial_loop(repeats: int) -> tuple[float, int, float]:
    """(median wall time per trial [s], steps, simulated time per trial [s]) in this process."""
    from cell.sim.plant import Plant

    model, spec, body = _cell()
    _, command = _paper_command(model)
    with Plant(spec, body) as plant:
        record = plant.throw(command)  # warm-up
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            record = plant.throw(command)
            walls.append(time.perf_counter() - t0)
    return statistics.median(walls), record.t.size, float(record.t[-1] + record.time_step)


def _learn(goal, seed=0, trials=8, confirm=3, spec_change=None):
    from cell.learn import LearnOptions, learn
    from cell.run.sim_thrower import SimThrower
    from cell.plan import plan
    from cell.sim.plant import Plant

    model, spec, body = _cell()
    if spec_change:
        spec = spec_change(spec)
    planning = [0.0]

    def planner(m, z):
        t0 = time.perf_counter()
        try:
            return plan(m, z)
        finally:
            planning[0] += time.perf_counter() - t0

    t0 = time.perf_counter()
    with Plant(spec, body) as plant:
        thrower = SimThrower(plant, model, seed)
        run = learn(model, goal, thrower, planner, LearnOptions(max_trials=trials, confirm_trials=confirm))
        sim = sum(t.record.wall_time_s for t in thrower.thrown)
    return run, time.perf_counter() - t0, planning[0], sim


def _true_trials_to_tolerance(run):
    from cell.learn import TargetTolerance

    on = [t.error_true is not None and t.error_true.within(TargetTolerance()) for t in run.trials]
    if not on or not on[-1]:
        return None
    k = len(on)
    while k > 1 and on[k - 2]:
        k -= 1
    return k


def _fmt_err(e) -> str:
    return "        -" if e is None else f"{e.position_m * 1e3:7.3f} mm {np.degrees(e.phi_rad):7.4f}° {e.ydot_mps:7.4f} m/s"


def section_trial(args) -> None:
    print("== one trial: the paper's throw on the default plant")
    wall, steps, sim = _trial_loop(args.repeats)
    print(f"   {steps} steps of 0.5 ms = {sim:.3f} s simulated; wall {wall * 1e3:.1f} ms per trial "
          f"(median of {args.repeats}); {sim / wall:.1f} simulated s per wall s; {wall / steps * 1e6:.1f} µs per step")
    print("== one learning run of the paper's goal (as `cell throw --goal 0 0.4 150 0` runs it: 10 trials max, 1 confirmation)")
    run, total, planning, simulation = _learn(PAPER_GOAL, trials=10, confirm=1)
    print(f"   converged {run.converged}, trials to tolerance {run.trials_to_tolerance} (true: {_true_trials_to_tolerance(run)}), "
          f"{len(run.trials)} trials: wall {total:.2f} s = planning {planning:.2f} s + simulation {simulation:.2f} s + camera/other")
    for t in run.trials:
        print(f"   trial {t.index}: true {_fmt_err(t.error_true)}   measured {_fmt_err(t.error_measured)}   {t.observation.grasp} {t.note}")


def _scaling_worker(repeats: int) -> tuple[float, float]:
    t0 = time.perf_counter()
    wall, _, _ = _trial_loop(repeats)
    return wall, time.perf_counter() - t0


def section_scaling(args) -> None:
    print("== scaling: the trial loop in 1 and in 2 processes at once")
    ctx = mp.get_context("spawn")
    with ctx.Pool(1) as pool:
        [(w1, _)] = pool.map(_scaling_worker, [args.repeats])
    with ctx.Pool(2) as pool:
        t0 = time.perf_counter()
        res = pool.map(_scaling_worker, [args.repeats] * 2)
    w2 = [w for w, _ in res]
    rate1, rate2 = 1 / w1, sum(1 / w for w in w2)
    print(f"   1 process : {w1 * 1e3:.1f} ms per trial, {rate1:.1f} trials/s")
    print(f"   2 processes: {w2[0] * 1e3:.1f} and {w2[1] * 1e3:.1f} ms per trial, {rate2:.1f} trials/s in total "
          f"(speed-up {rate2 / rate1:.2f}× on {mp.cpu_count()} cores)")


def _suite_worker(goal):
    run, total, planning, simulation = _learn(goal)
    first = run.trials[0].error_true
    return (goal, run.converged, run.trials_to_tolerance, _true_trials_to_tolerance(run), len(run.trials),
            (first.position_m, first.phi_rad, first.ydot_mps), total, planning, run.reason)


def section_suite(args) -> None:
    from cell.learn.suite import reachable_goals

    model, _, _ = _cell()
    goals = [PAPER_GOAL] + reachable_goals(model, args.goals - 1, seed=args.seed)
    print(f"== suite: {len(goals)} reachable goals (seed {args.seed}; the paper's first), 8 trials with 3 confirmations, 2 processes")
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(2) as pool:
        rows = pool.map(_suite_worker, goals)
    wall = time.perf_counter() - t0
    print("   goal (x m, y m, φ °, ẏ m/s)       first true error                   true ttt  measured ttt  trials  wall s")
    for goal, conv, ttt_m, ttt_t, n, (p, f, v), total, planning, reason in rows:
        print(f"   ({goal[0]:+.3f}, {goal[1]:.3f}, {np.degrees(goal[2]):6.1f}, {goal[3]:+.2f})  "
              f"{p * 1e3:6.2f} mm {np.degrees(f):6.3f}° {v:.4f} m/s   {ttt_t!s:>5}  {ttt_m!s:>10}   {n:6d}  {total:5.2f}"
              + ("" if conv else f"   NOT converged: {reason}"))
    true_ttt = [r[3] for r in rows]
    counts = {k: true_ttt.count(k) for k in sorted(set(true_ttt), key=lambda x: (x is None, x or 0))}
    large = sum(1 for r in rows if r[5][0] >= 5e-3 or r[5][1] >= np.radians(0.5))
    print(f"   true trials to tolerance ({TOL_TEXT}), distribution: "
          + ", ".join(f"{k}: {v} goal{'s' if v > 1 else ''}" for k, v in counts.items()))
    print(f"   converged {sum(r[1] for r in rows)}/{len(rows)}; first trial large (≥ 5 mm or ≥ 0.5°) {large}/{len(rows)}; "
          f"all within 5 trials: {all(k is not None and k <= 5 for k in true_ttt)}")
    print(f"   wall per learning run: median {statistics.median(r[6] for r in rows):.2f} s, max {max(r[6] for r in rows):.2f} s; "
          f"suite {wall:.1f} s in 2 processes")


def _bearing(spec):
    return dataclasses.replace(
        spec,
        contact=dataclasses.replace(spec.contact, plate_friction=0.5),
        stoppers=dataclasses.replace(spec.stoppers, outer_clearance=1e-4),
    )


def section_push(args) -> None:
    from cell.run.sim_thrower import command_from_plan
    from cell.plan import plan
    from cell.sim.plant import Plant

    model, spec, body = _cell()
    print("== push: the part bearing on the outer stopper at release (plate μ 0.5, outer clearance 0.1 mm)")
    print("   virtual φ → plan's θ̇_t → spin lost at the stopper → true φ at the paper's (x, y, ẏ)")
    best = -np.inf
    with Plant(_bearing(spec), body) as plant:
        for phi_deg in range(140, 205, 10 if args.quick else 5):
            goal = PAPER_GOAL.copy()
            goal[2] = np.radians(phi_deg)
            result = plan(model, goal)
            if not result.feasible:
                print(f"   {phi_deg:4d}°: {result.reason}")
                continue
            record = plant.throw(command_from_plan(result, model, result.release.flight_time + 0.003))
            z = record.goal_state(result.release.flight_time)
            best = max(best, np.degrees(z[2]))
            print(f"   {phi_deg:4d}°: θ̇_t {result.release.theta_dot:5.2f} rad/s, spin change {record.separation.spin_change:+.2f} rad/s "
                  f"(stopper contact {record.separation.stopper_end * 1e3:.1f} ms) → φ {np.degrees(z[2]):6.1f}°, "
                  f"x {z[0] * 1e3:+.1f} mm, y {z[1] * 1e3:.1f} mm")
    print(f"   the largest φ reached is {best:.1f}° < 150°: the paper's goal is out of reach on this plant")
    run, total, _, _ = _learn(PAPER_GOAL, trials=6, confirm=1, spec_change=_bearing)
    print(f"   learning: converged {run.converged} — {run.reason} ({len(run.trials)} trials, {total:.1f} s)")
    for t in run.trials:
        print(f"   trial {t.index}: true {_fmt_err(t.error_true)}  {t.note}")


def section_dt(args) -> None:
    from cell.sim.grasp import relative_pose
    from cell.sim.plant import Plant

    model, spec, body = _cell()
    result, command = _paper_command(model)
    print("== dt: the paper's first throw at several time steps (the controller runs at the plant rate)")
    for dt in (1 / 240, 1 / 1000, 1 / 2000, 1 / 4000, 1 / 8000):
        s = dataclasses.replace(spec, sim=dataclasses.replace(spec.sim, time_step=dt))
        with Plant(s, body) as plant:
            t0 = time.perf_counter()
            record = plant.throw(command)
            wall = time.perf_counter() - t0
        z = record.goal_state(result.release.flight_time)
        e = PAPER_GOAL - z
        i = record.release_index
        sink = (relative_pose(record.theta[:i], record.state[:i])[:, 1] - record.placement.height).min()
        print(f"   {dt * 1e3:6.3f} ms: error x {e[0] * 1e3:+6.2f} mm y {e[1] * 1e3:+5.2f} mm φ {np.degrees(e[2]):+6.3f}° "
              f"ẏ {e[3]:+.4f} m/s; grasp {record.grasp.state:7s}; sink {-sink * 1e3:.3f} mm; {wall * 1e3:.0f} ms")


SECTIONS = {"trial": section_trial, "scaling": section_scaling, "suite": section_suite, "push": section_push, "dt": section_dt}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--section", choices=["all", *SECTIONS], default="all")
    parser.add_argument("--goals", type=int, default=12, help="suite size, the paper's goal included (default 12)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--quick", action="store_true", help="fewer repeats and goals")
    args = parser.parse_args()
    if args.quick:
        args.repeats, args.goals = 5, min(args.goals, 10)
    for name, section in SECTIONS.items():
        if args.section in ("all", name):
            section(args)


if __name__ == "__main__":
    main()

"""A compiled job as one JSON object (SI units, radians) or as a table for people."""

from __future__ import annotations

import math

import numpy as np

from cell.json_numbers import finite_or_none as _num

from .compiler import CompiledJob, ThrowGoal


def goal_to_dict(g: ThrowGoal) -> dict:
    """One goal; the keys of the issue's contract first, then details."""
    c = g.clearance
    rel = g.plan.release if g.plan is not None and g.plan.feasible else None
    target_bodies = [b for b in (c.bodies if c else ()) if b.kind != "obstacle"]
    return {
        "order": g.order,
        "part": g.part,
        "resting_pose": g.resting_pose,
        "target": g.target,
        "x": _num(g.x),
        "y": _num(g.y),
        "phi": _num(g.phi),
        "ydot": _num(g.ydot),
        "ydot_window": [[_num(w.lo), _num(w.hi)] for w in g.windows],
        "rule": g.rule,
        "clearance_m": _num(c.obstacle_slack) if c else None,
        "bounded_by": list(g.bounded_by),
        "release": None if rel is None else {
            "theta": rel.theta, "theta_dot": rel.theta_dot, "radius": rel.radius, "flight_time": rel.flight_time,
        },
        "feasible": g.feasible,
        "reason": g.reason,
        "why": g.why,
        "ydot_window_bounds": [[w.lo_bound, w.hi_bound] for w in g.windows],
        "arm_ydot_window": [[_num(lo), _num(hi)] for lo, hi in g.arm_windows],
        "margin": _num(g.plan.objective) if rel is not None else None,
        "approach_deg": _num(np.degrees(g.approach)) if g.approach is not None else None,
        "clearance_by": (min((b for b in c.bodies if b.kind == "obstacle"), key=lambda b: b.slack).name
                         if c and any(b.kind == "obstacle" for b in c.bodies) else None),
        "target_clearance_m": _num(min(b.slack for b in target_bodies)) if target_bodies else None,
        "bodies": [{"name": b.name, "kind": b.kind, "required_m": b.required, "distance_m": _num(b.distance),
                    "time_s": _num(b.time)} for b in c.bodies] if c else [],
    }


def job_to_dict(job: CompiledJob) -> dict:
    return {"job": job.job, "feasible": job.feasible, "goals": [goal_to_dict(g) for g in job.goals],
            "compile_time_s": job.compile_time_s, "cached": job.cached}


def format_table(job: CompiledJob) -> str:
    """A table: one row per throw, then why each ẏ was chosen or why a goal has no throw."""
    head = f"{'#':>2}  {'part':<8} {'pose':<9} {'target':<14} {'x [m]':>7} {'y [m]':>7} {'φ [°]':>7} {'ẏ [m/s]':>8}  " \
           f"{'rule':<9} {'window [m/s], bounded by':<44} {'clear [mm]':>10}"
    when = "read from the compile cache" if job.cached else f"compiled in {job.compile_time_s:.1f} s"
    lines = [f"job {job.job}: {len(job.goals)} throw(s), {when}", head, "-" * len(head)]
    notes = []
    for g in job.goals:
        w = g.window
        window = f"[{w.lo:.3f}, {w.hi:.3f}] {w.lo_bound} / {w.hi_bound}" if w else \
            (", ".join(f"[{v.lo:.3f}, {v.hi:.3f}]" for v in g.windows) or "none")
        ydot = f"{g.ydot:8.3f}" if g.ydot is not None else f"{'—':>8}"
        clear = f"{g.clearance.obstacle_slack * 1e3:10.1f}" if g.clearance and math.isfinite(g.clearance.obstacle_slack) else f"{'—':>10}"
        phi = f"{np.degrees(g.phi):7.1f}" if math.isfinite(g.phi) else f"{'—':>7}"
        x, y = (0.0 if abs(v) < 5e-4 else v for v in (g.x, g.y))  # no "-0.000"
        lines.append(f"{g.order:>2}  {g.part:<8} {g.resting_pose:<9} {g.target:<14} {x:7.3f} {y:7.3f} {phi} {ydot}  "
                     f"{g.rule:<9} {window:<44} {clear}")
        notes.append(f"{g.order:>2}  " + (g.why if g.feasible else f"NO THROW: {g.reason}"))
    return "\n".join(lines + [""] + notes)

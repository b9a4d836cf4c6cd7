"""A plan as JSON (SI, radians) and as a readable summary."""

from __future__ import annotations


import numpy as np

from ..json_numbers import finite_or_none as _num
from ..model import GROUPS, ThrowModel
from .result import PlanResult, display


def plan_to_dict(result: PlanResult, model: ThrowModel, wall_clock: bool = True) -> dict:
    """The JSON object of ``cell plan --json`` (see the README for its fields)."""
    x, y, phi, ydot = (float(v) for v in result.goal)
    rel = result.release
    out = {
        "status": result.status.value,
        "feasible": bool(result.feasible),
        "reason": result.reason,
        "method": result.method,
        "objective_name": result.objective_name,
        "objective": _num(result.objective),
        "goal": {"x": x, "y": y, "phi": phi, "ydot": ydot},
        "release": None
        if rel is None
        else {
            "theta": rel.theta,
            "theta_dot": rel.theta_dot,
            "radius": rel.radius,
            "flight_time": rel.flight_time,
            "time": rel.time,
        },
        "start": None if result.start_theta is None else {"theta": result.start_theta},
        "margins": None if result.margins is None else {k: _num(v) for k, v in result.margins.items()},
        "margins_normalised": None
        if result.margins_normalised is None
        else {k: _num(v) for k, v in result.margins_normalised.items()},
        "binding": [_report(r) for r in result.binding],
        "violated": [_report(r) for r in result.violated],
        "part": {
            "mass": model.part.mass,
            "inertia": model.part.inertia,
            "d": model.d,
            "l_A": model.part.l_A,
            "l_B": model.part.l_B,
        },
        "gravity": model.gravity,
        "samples": None
        if result.samples is None
        else {
            name: [float(v) for v in getattr(result.samples, name)]
            for name in ("t", "theta", "theta_dot", "theta_ddot", "tau")
        },
        "solver": {
            "name": result.stats.solver,
            "starts": int(result.stats.starts),
            "converged": int(result.stats.converged),
            "feasible": int(result.stats.feasible),
            "iterations": int(result.stats.iterations),
            "start_objectives": [_num(r.objective) for r in result.stats.records],
        },
    }
    if wall_clock:  # not in a run's log, whose payloads a seed reproduces byte for byte
        out["solve_time_s"] = result.stats.solve_time_s
    if result.certificate is not None:
        out["certificate"] = {"upper_bound": _num(result.certificate.upper_bound), "gap": _num(result.certificate.gap)}
    if result.start_search is not None:
        out["start_search"] = {
            "theta": [float(t) for t in result.start_search.theta],
            "objective": [_num(v) for v in result.start_search.objective],
        }
    return out


def windows_to_dict(w) -> dict:
    """The JSON object of ``cell plan --ydot-window --json``."""
    return {
        "goal": {"x": w.x, "y": w.y, "phi": w.phi},
        "windows": [[lo, hi] for lo, hi in w.windows],
        "window_margins": list(w.window_margins),
        "best_ydot": w.best_ydot,
        "grid": [float(v) for v in w.grid],
        "margin": [_num(v) for v in w.margin],
    }


def format_windows(w) -> str:
    lines = [f"goal      x = {w.x:.4f} m, y = {w.y:.4f} m, φ = {np.degrees(w.phi):.2f}°"]
    if not w.windows:
        lines.append("windows   none: no vertical velocity at this goal gives a feasible throw")
    for (lo, hi), m in zip(w.windows, w.window_margins):
        lines.append(f"window    ẏ ∈ [{lo:+.3f}, {hi:+.3f}] m/s, smallest margin across it {m:.3f} of scale")
    if w.best_ydot is not None:
        lines.append(f"best      ẏ = {w.best_ydot:+.2f} m/s (largest margin {np.nanmax(w.margin):.3f})")
    return "\n".join(lines)


def _report(r) -> dict:
    return {"name": r.name, "group": r.group, "slack": float(r.slack), "normalised": float(r.normalised), "time": _num(r.time)}


def format_summary(result: PlanResult, model: ThrowModel) -> str:
    """A few lines a person reads: verdict, release, margins, what binds."""
    x, y, phi, ydot = result.goal
    lines = [
        f"goal      x = {x:.4f} m, y = {y:.4f} m, φ = {np.degrees(phi):.2f}°, ẏ = {ydot:.3f} m/s",
        f"status    {result.status.value}" + (f" — {result.reason}" if result.reason else ""),
    ]
    if result.release is not None:
        r = result.release
        lines += [
            f"release   θ_t = {r.theta:.4f} rad ({np.degrees(r.theta):.2f}°), θ̇_t = {r.theta_dot:.3f} rad/s, "
            f"r = {r.radius * 1e3:.1f} mm, t_f = {r.flight_time:.4f} s",
            f"motion    from θ_0 = {result.start_theta:.4f} rad at rest, release at t_t = {r.time:.4f} s",
        ]
    if result.margins is not None:
        lines.append(f"margins   ({result.objective_name} objective {result.objective:.4g}; dense grid, slack > 0 holds)")
        for g in GROUPS:
            value, unit = display(g, result.margins[g])
            lines.append(f"  {g:<10}{value:>10.3f} {unit:<6} ({result.margins_normalised[g]:+.3f} of scale)")
    for r in result.binding[:3]:
        lines.append(f"binding   {r.describe()}")
    for r in result.violated[:3]:
        lines.append(f"violated  {r.describe()}")
    if result.certificate is not None and np.isfinite(result.certificate.gap):
        c = result.certificate
        lines.append(f"optimal   smallest margin within {c.gap:.2e} of the bound {c.upper_bound:.4f} set by the release instant")
    s = result.stats
    if result.method == "convex":
        lines.append(
            f"solver    {s.solver}: {s.starts} phase-plane solves (start-angle search and final), "
            f"then {s.iterations} SLSQP iterations polishing the B-spline, {s.solve_time_s * 1e3:.0f} ms"
        )
    else:
        lines.append(
            f"solver    {s.solver}: {s.feasible}/{s.starts} starts feasible, {s.converged} converged, "
            f"{s.iterations} iterations, {s.solve_time_s * 1e3:.0f} ms"
        )
    return "\n".join(lines)

"""Dense verification of a plan: every constraint between the knots too.

The paper samples (14)–(19) at the knots only; a plan that violates a
constraint between knots is not feasible. Every planner's output passes
through :func:`verify`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import GROUPS, ThrowModel, bspline, throw_constraints
from ..model.tolerances import TOL
from .result import ConstraintReport, Samples, Trajectory

DENSE_PER_SEGMENT = 30  # ≥ 20 per segment as promised; 301 samples for n = 10


@dataclass(frozen=True)
class Verification:
    samples: Samples
    margins_normalised: np.ndarray  # (6,) per group, including the rest before the motion
    margins: np.ndarray  # (6,) physical units
    reports: tuple[ConstraintReport, ...]  # every row at its tightest instant
    feasible: bool

    def binding(self, tol: float = TOL.binding) -> tuple[ConstraintReport, ...]:
        floor = min(r.normalised for r in self.reports)
        return tuple(r for r in self.reports if r.normalised <= floor + tol)

    def violated(self) -> tuple[ConstraintReport, ...]:
        return tuple(r for r in self.reports if r.normalised < TOL.feasible_margin)


def verify(model: ThrowModel, radius: float, trajectory: Trajectory, per_segment: int = DENSE_PER_SEGMENT) -> Verification:
    """Evaluate (4)–(9) on a dense grid over [0, t_t] and the static rest at θ(0)."""
    cons = throw_constraints(model, radius)
    n = trajectory.n_segments
    tau = bspline.uniform_grid(n, per_segment)
    P, dP, ddP = bspline.matrices_at(tau, n)
    dt = trajectory.dt
    theta, theta_dot, theta_ddot = P @ trajectory.ctrl, dP @ trajectory.ctrl / dt, ddP @ trajectory.ctrl / dt**2
    t = tau * dt
    slacks = cons.slacks(theta, theta_dot, theta_ddot)
    grasp = cons.grasp_rows
    static = cons.slacks(theta[:1], 0.0, 0.0, rows=grasp)[0]

    reports = []
    for k, name in enumerate(cons.names):
        i = int(np.argmin(slacks[:, k]))
        value, when = slacks[i, k], t[i]
        if k in grasp:
            s = static[np.flatnonzero(grasp == k)[0]]
            if s < value:
                value, when = s, np.nan
        group = cons.groups[k]
        reports.append(ConstraintReport(name, GROUPS[group], float(value * cons.scales[group]), float(value), float(when)))
    margins_n = np.full(len(GROUPS), np.inf)
    for r in reports:
        g = GROUPS.index(r.group)
        margins_n[g] = min(margins_n[g], r.normalised)
    q = model.quantities(radius, theta, theta_dot, theta_ddot)
    samples = Samples(t, theta, theta_dot, theta_ddot, q["tau"], q["N"], q["M_A"], q["M_B"])
    feasible = bool(np.all(margins_n >= TOL.feasible_margin) and np.all(np.isfinite(margins_n)))
    return Verification(samples, margins_n, margins_n * cons.scales, tuple(reports), feasible)

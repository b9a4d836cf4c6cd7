"""The paper's planning NLP (Section IV) as plain arrays, for any NLP solver.

Variables x = [θ̂_{−1} … θ̂_{n+1}, Δt, d̃ (6), s]:
    θ̂   (n+3,) B-spline control points [rad]
    Δt  knot spacing [s], Δt_min ≤ Δt ≤ Δt_max
    d̃   (6,) normalised margins (ΔN, ΔM_A, ΔM_B, Δθ, Δθ̇, Δτ over their scales)
    s   the smallest margin (``maxmin`` objective only; fixed at 0 for ``paper``)

Equalities (all linear in x):
    θ̇(0) = 0 (25);  θ(t_n) = θ_t and θ̇(t_n) = θ̇_t, the release from the flight
    inverse (23).
Inequalities (≥ 0):
    slack_k(θ_i, θ̇_i, θ̈_i) − d̃_{g(k)} at every constraint point i (14)–(19)
    (the knots, plus any points added by the caller);
    grasp slacks at rest at θ(0) before the motion − d̃ (the part rests stably);
    d̃_g − s (``maxmin``).
Objective (minimised):
    ``paper``:  −½ d̃ᵀ d̃  (eq 22 with W = I on normalised margins; d̃ ≥ 0)
    ``maxmin``: −(s + ε Σ d̃)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import GROUPS, ConstraintSet, ThrowModel, bspline, throw_constraints

OBJECTIVES = ("maxmin", "paper")
MARGIN_CAP = 10.0  # normalised margins beyond this mean nothing; keeps the box bounded
PAPER_START_MARGIN = 0.05  # smallest starting margin for the ``paper`` objective (see with_margins)


def distinct_sorted(values) -> np.ndarray:
    """``np.unique`` of ``values`` (any shape, flattened; no NaN): its distinct values, ascending, in their dtype.

    Not np.unique itself: in numpy 2 it asks ``np.ma.is_masked``, and importing numpy.ma is ~12 ms of a fresh
    ``cell plan`` (tests/test_startup.py)."""
    a = np.sort(np.asarray(values).ravel())
    return a[np.concatenate(([True], a[1:] != a[:-1]))] if a.size else a


@dataclass(frozen=True)
class NLPOptions:
    n_segments: int = 10
    dt_min: float = 0.001  # s: a 10 ms throw; the phase-plane optimum can be a 25 ms full-torque flick
    dt_max: float = 0.100  # s: the paper's Δt_max
    objective: str = "maxmin"
    tie_break: float = 1e-3  # ε: weight of Σ d̃ beside the smallest margin

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {self.objective!r} (expected one of {', '.join(OBJECTIVES)})")
        if self.n_segments < 2:
            raise ValueError("n_segments must be >= 2")
        if not (0 < self.dt_min < self.dt_max):
            raise ValueError("need 0 < dt_min < dt_max")


class ThrowNLP:
    """The NLP for one model, one release u and one set of constraint points."""

    def __init__(self, model: ThrowModel, release_u, options: NLPOptions, extra_tau=()):
        self.model = model
        self.options = options
        self.theta_t, self.theta_dot_t, self.radius, self.flight_time = (float(v) for v in release_u)
        n = options.n_segments
        self.n = n
        self.cons: ConstraintSet = throw_constraints(model, self.radius)
        self.tau = distinct_sorted(np.concatenate([bspline.uniform_grid(n, 1), np.asarray(extra_tau, float)]))
        self.P, self.dP, self.ddP = bspline.matrices_at(self.tau, n)
        self.P0 = bspline.matrices_at([0.0], n)[0][0]
        self.grasp = self.cons.grasp_rows
        self.i_dt = n + 3
        self.i_m = n + 4
        self.i_s = n + 10
        self.size = n + 11
        k = len(self.cons.names)
        self.G = np.zeros((k, 6))
        self.G[np.arange(k), self.cons.groups] = 1.0

    # ----- layout -------------------------------------------------------------------------
    def split(self, x):
        return x[: self.n + 3], x[self.i_dt], x[self.i_m : self.i_m + 6], x[self.i_s]

    def bounds(self) -> list[tuple[float, float]]:
        a = self.model.arm
        lo_m = 0.0 if self.options.objective == "paper" else -MARGIN_CAP
        b = [(a.theta_min - 1.0, a.theta_max + 1.0)] * (self.n + 3)
        b.append((self.options.dt_min, self.options.dt_max))
        b += [(lo_m, MARGIN_CAP)] * 6
        b.append((0.0, 0.0) if self.options.objective == "paper" else (-MARGIN_CAP, MARGIN_CAP))
        return b

    # ----- motion at the constraint points ------------------------------------------------
    def motion(self, x):
        ctrl, dt, _, _ = self.split(x)
        return self.P @ ctrl, self.dP @ ctrl / dt, self.ddP @ ctrl / dt**2

    # ----- objective ----------------------------------------------------------------------
    def objective(self, x):
        _, _, m, s = self.split(x)
        grad = np.zeros(self.size)
        if self.options.objective == "paper":
            grad[self.i_m : self.i_m + 6] = -m
            return -0.5 * float(m @ m), grad
        eps = self.options.tie_break
        grad[self.i_m : self.i_m + 6] = -eps
        grad[self.i_s] = -1.0
        return -(s + eps * float(m.sum())), grad

    def objective_value(self, margins_normalised) -> float:
        """The objective (as maximised) for given normalised margins (6,)."""
        m = np.minimum(np.asarray(margins_normalised, float), MARGIN_CAP)
        if self.options.objective == "paper":
            m = np.maximum(m, 0.0)  # eq (22) is defined over margins ≥ 0
            return 0.5 * float(m @ m)
        return float(m.min() + self.options.tie_break * m.sum())

    # ----- equalities ---------------------------------------------------------------------
    def eq(self, x):
        ctrl, dt, _, _ = self.split(x)
        n = self.n
        return np.array(
            [
                ctrl[2] - ctrl[0],  # θ̇(0) = 0
                (ctrl[n] + 4 * ctrl[n + 1] + ctrl[n + 2]) / 6 - self.theta_t,
                (ctrl[n + 2] - ctrl[n]) / 2 - dt * self.theta_dot_t,  # θ̇(t_n)Δt = θ̇_t Δt
            ]
        )

    def eq_jac(self, x):
        n = self.n
        J = np.zeros((3, self.size))
        J[0, 2], J[0, 0] = 1.0, -1.0
        J[1, n], J[1, n + 1], J[1, n + 2] = 1 / 6, 4 / 6, 1 / 6
        J[2, n + 2], J[2, n] = 0.5, -0.5
        J[2, self.i_dt] = -self.theta_dot_t
        return J

    # ----- inequalities -------------------------------------------------------------------
    def ineq(self, x):
        ctrl, dt, m, s = self.split(x)
        th, w, a = self.motion(x)
        S = self.cons.slacks(th, w, a) - (self.G @ m)[None, :]
        static = self.cons.slacks(self.P0 @ ctrl, 0.0, 0.0, rows=self.grasp)[0] - (self.G[self.grasp] @ m)
        parts = [S.ravel(), static]
        if self.options.objective == "maxmin":
            parts.append(m - s)
        return np.concatenate(parts)

    def ineq_jac(self, x):
        ctrl, dt, m, s = self.split(x)
        th, w, a = self.motion(x)
        Sth, Sw, Sa = self.cons.slack_derivatives(th, w)  # (p, k) each
        p, k = Sth.shape
        nc = self.n + 3
        # ∂θ_i/∂ctrl = P_i, ∂θ̇_i/∂ctrl = dP_i/Δt, ∂θ̈_i/∂ctrl = ddP_i/Δt²
        d_ctrl = (
            Sth[:, :, None] * self.P[:, None, :]
            + Sw[:, :, None] * (self.dP / dt)[:, None, :]
            + Sa[:, :, None] * (self.ddP / dt**2)[:, None, :]
        )
        d_dt = Sw * (-w / dt)[:, None] + Sa * (-2.0 * a / dt)[:, None]
        J_main = np.zeros((p, k, self.size))
        J_main[:, :, :nc] = d_ctrl
        J_main[:, :, self.i_dt] = d_dt
        J_main[:, :, self.i_m : self.i_m + 6] = -self.G[None, :, :]
        J_main = J_main.reshape(p * k, self.size)

        th0 = self.P0 @ ctrl
        s_th0 = self.cons.slack_derivatives(th0, 0.0, rows=self.grasp)[0][0]  # (g,)
        J_static = np.zeros((self.grasp.size, self.size))
        J_static[:, :nc] = s_th0[:, None] * self.P0[None, :]
        J_static[:, self.i_m : self.i_m + 6] = -self.G[self.grasp]
        blocks = [J_main, J_static]
        if self.options.objective == "maxmin":
            J_s = np.zeros((6, self.size))
            J_s[:, self.i_m : self.i_m + 6] = np.eye(6)
            J_s[:, self.i_s] = -1.0
            blocks.append(J_s)
        return np.vstack(blocks)

    # ----- starting points ----------------------------------------------------------------
    def random_start(self, rng: np.random.Generator) -> np.ndarray:
        """A random smooth rest-to-release motion (not necessarily feasible)."""
        a = self.model.arm
        lo = max(a.theta_min + 0.02, self.theta_t - 2.5)
        hi = self.theta_t - 0.05
        theta0 = rng.uniform(lo, hi) if hi > lo else lo
        # an average speed between a third and all of the release speed
        duration = (self.theta_t - theta0) / (self.theta_dot_t * rng.uniform(1 / 3, 1.0))
        dt = float(np.clip(duration / self.n, self.options.dt_min, self.options.dt_max))
        T = dt * self.n
        tt = np.linspace(0, T, 8 * self.n + 1)
        s = tt / T
        # cubic Hermite from (θ0, 0) to (θ_t, θ̇_t) plus a random smooth bump
        h00, h01, h11 = 2 * s**3 - 3 * s**2 + 1, -2 * s**3 + 3 * s**2, s**3 - s**2
        theta = h00 * theta0 + h01 * self.theta_t + h11 * T * self.theta_dot_t
        theta += rng.normal(0, 0.1) * np.sin(np.pi * s) ** 2
        ctrl = bspline.fit(tt, theta, self.n, dt)
        return self.with_margins(ctrl, dt)

    def with_margins(self, ctrl, dt) -> np.ndarray:
        """A point x with the margin variables set to what (ctrl, dt) achieves."""
        x = np.zeros(self.size)
        x[: self.n + 3] = ctrl
        x[self.i_dt] = dt
        th, w, a = self.motion(x)
        S = self.cons.slacks(th, w, a)
        static = self.cons.slacks(self.P0 @ ctrl, 0.0, 0.0, rows=self.grasp)
        m = np.minimum(self.cons.group_margins(S), self.cons.group_margins(static, rows=self.grasp))
        if self.options.objective == "paper":
            # d̃ = 0 is a stationary point of −½d̃ᵀd̃: never start a margin there
            m = np.clip(m, PAPER_START_MARGIN, MARGIN_CAP)
        else:
            m = np.clip(m, -MARGIN_CAP, MARGIN_CAP)
        x[self.i_m : self.i_m + 6] = m
        x[self.i_s] = 0.0 if self.options.objective == "paper" else m.min()
        return x


__all__ = ["GROUPS", "NLPOptions", "OBJECTIVES", "ThrowNLP"]

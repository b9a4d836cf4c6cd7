"""The named constraints (4)–(9) in one contract, shared by every planner.

Each row is a linear form over the motion features (see :mod:`forms`) whose
value is a *normalised slack*: positive when the constraint holds, in units
of its group's scale. A group's margin (the paper's ΔN, ΔM_A, ...) is the
smallest slack of its rows over the instants considered.

    group      rows                                   scale
    N          N / (m g)                              m g
    M_A        −M_A / (m g l_A)                       m g l_A
    M_B        M_B / (m g l_B)                        m g l_B
    theta      (θ − θ_min), (θ_max − θ)               π/2
    theta_dot  (θ̇ + θ̇_max), (θ̇_max − θ̇)              θ̇_max
    tau        ξ(|θ̇|) ∓ τ, one row per line of ξ      τ_max
               and per sign of θ̇ (ξ is concave)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .forms import ONE, TH, W, feature_derivatives, features
from .arm import ArmModel, torque_form
from .grasp import slip_form
from .nominal import ThrowModel

GROUPS = ("N", "M_A", "M_B", "theta", "theta_dot", "tau")
GRASP_GROUPS = (0, 1, 2)


@dataclass(frozen=True)
class ConstraintSet:
    """Constraint rows for one model and throwing radius.

    Attributes
    ----------
    names : (k,) row labels, e.g. ``"tau<=xi[0]+"``.
    groups : (k,) int, index into :data:`GROUPS`.
    coeffs : (k, 7) float, normalised slack = coeffs @ features.
    scales : (6,) float, physical units per normalised unit of each group.
    """

    names: tuple[str, ...]
    groups: np.ndarray
    coeffs: np.ndarray
    scales: np.ndarray
    speed_side: np.ndarray  # (k,) int: +1 / −1 rows that can bind only for θ̇ ≥ 0 / θ̇ ≤ 0, 0 always

    @cached_property  # (asked for at every solve)
    def forward_rows(self) -> np.ndarray:
        """Rows that matter for a motion with θ̇ ≥ 0 (the others are implied there)."""
        return np.flatnonzero(self.speed_side >= 0)

    @cached_property
    def grasp_rows(self) -> np.ndarray:
        return np.flatnonzero(np.isin(self.groups, GRASP_GROUPS))

    def slacks(self, theta, theta_dot, theta_ddot, rows=None) -> np.ndarray:
        """(n, k) normalised slacks at n instants."""
        C = self.coeffs if rows is None else self.coeffs[rows]
        return features(theta, theta_dot, theta_ddot) @ C.T

    def slack_derivatives(self, theta, theta_dot, rows=None):
        """∂slack/∂θ, ∂slack/∂θ̇, ∂slack/∂θ̈ — each (n, k)."""
        C = self.coeffs if rows is None else self.coeffs[rows]
        d_th, d_w, d_a = feature_derivatives(theta, theta_dot)
        return d_th @ C.T, d_w @ C.T, d_a @ C.T

    def group_margins(self, slacks: np.ndarray, rows=None) -> np.ndarray:
        """(6,) smallest normalised slack per group (+inf for a group absent)."""
        groups = self.groups if rows is None else self.groups[rows]
        col_min = slacks.min(axis=0) if slacks.ndim == 2 else slacks
        out = np.full(len(GROUPS), np.inf)
        np.minimum.at(out, groups, col_min)
        return out


def throw_constraints(model: ThrowModel, radius: float) -> ConstraintSet:
    """The rows of (4)–(9) for ``model`` with the part at throwing radius ``radius`` [m]."""
    part, arm, g = model.part, model.arm, model.gravity
    m = part.mass
    scales = np.array(
        [m * g, m * g * part.l_A, m * g * part.l_B, np.pi / 2, arm.theta_dot_max, arm.torque_max]
    )
    grasp = model.grasp_forms(radius)
    return _constraint_set(arm, scales, model.torque_form(radius), grasp)


def carry_constraints(model: ThrowModel, radius: float) -> ConstraintSet:
    """The throw's rows and one more of the grasp: ``slip`` (μN + F ≥ 0, the plate's friction holds the part
    from sliding toward the outer stopper, normalised by m g), for carrying the part between rests."""
    base = throw_constraints(model, radius)
    part = model.part
    row = slip_form(part, radius, model.d, model.gravity, model.arm.plate_friction) / base.scales[0]
    return ConstraintSet(("slip",) + base.names, np.concatenate([[0], base.groups]), np.vstack([row, base.coeffs]),
                         base.scales, np.concatenate([[0], base.speed_side]))


def arm_constraints(arm: ArmModel, gravity: float) -> ConstraintSet:
    """The rows of (7)–(9) for the arm alone, without a part (the grasp groups are empty; their scales are 1)."""
    scales = np.array([1.0, 1.0, 1.0, np.pi / 2, arm.theta_dot_max, arm.torque_max])
    return _constraint_set(arm, scales, torque_form(arm, 0.0, 0.0, 0.0, 0.0, gravity), None)


def _constraint_set(arm: ArmModel, scales: np.ndarray, tau: np.ndarray, grasp: np.ndarray | None) -> ConstraintSet:
    """The named rows: the grasp's (when ``grasp``, the (3, 7) forms of N, M_A, M_B, is given), the arm's, the torque's."""
    names: list[str] = []
    groups: list[int] = []
    rows: list[np.ndarray] = []
    sides: list[int] = []

    def add(name: str, group: int, row: np.ndarray, side: int = 0) -> None:
        names.append(name)
        groups.append(group)
        rows.append(row / scales[group])
        sides.append(side)

    if grasp is not None:
        add("N>0", 0, grasp[0])
        add("M_A<0", 1, -grasp[1])
        add("M_B>0", 2, grasp[2])
    unit = np.zeros(7)
    th = unit.copy()
    th[TH] = 1.0
    one = unit.copy()
    one[ONE] = 1.0
    w = unit.copy()
    w[W] = 1.0
    add("theta>=min", 3, th - arm.theta_min * one)
    add("theta<=max", 3, arm.theta_max * one - th)
    add("theta_dot>=-max", 4, w + arm.theta_dot_max * one, side=-1)
    add("theta_dot<=max", 4, arm.theta_dot_max * one - w, side=+1)
    a_k, b_k = arm.torque_curve.pieces()
    for k, (a, b) in enumerate(zip(a_k, b_k)):
        for sign, label in ((1.0, "+"), (-1.0, "-")):
            xi = a * one + sign * b * w  # a + b|θ̇| for this sign of θ̇
            add(f"tau<=xi[{k}]{label}", 5, xi - tau, side=int(sign))
            add(f"tau>=-xi[{k}]{label}", 5, xi + tau, side=int(sign))
    return ConstraintSet(tuple(names), np.array(groups), np.array(rows), scales, np.array(sides))

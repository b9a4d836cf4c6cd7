"""What a planner returns: a status, the trajectory, margins, and why.

Infeasibility is a result, never an exception (only malformed input raises).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ..model import bspline


class PlanStatus(str, Enum):
    """What a plan's JSON says of it: a feasible optimum, no feasible plan, or a planner that failed in itself."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    SOLVER_FAILED = "solver_failed"


class PlanFailure(str, Enum):
    """Why a plan is not feasible, as data (its reason says it in words, with the numbers); its status follows."""

    OUT_OF_REACH = "out_of_reach"  # no ballistic flight within the arm's box reaches the goal
    NO_FEASIBLE_MOTION = "no_feasible_motion"  # flights reach it, but no motion keeps every constraint
    SPLINE_VIOLATES = "spline_violates"  # the B-spline fitted to the phase-plane optimum breaks a constraint
    NOT_SOLVED = "not_solved"  # the numerical solver did not converge
    RAISED = "raised"  # the planner raised an exception
    TIME_LIMIT = "time_limit"  # the planner's wall-clock budget ran out

    @property
    def status(self) -> PlanStatus:
        infeasible = (PlanFailure.OUT_OF_REACH, PlanFailure.NO_FEASIBLE_MOTION, PlanFailure.SPLINE_VIOLATES)
        return PlanStatus.INFEASIBLE if self in infeasible else PlanStatus.SOLVER_FAILED

    @property
    def planner_broke(self) -> bool:
        """The planner failed in itself (raised, out of time): another goal would not help."""
        return self in (PlanFailure.RAISED, PlanFailure.TIME_LIMIT)


@dataclass(frozen=True)
class Trajectory:
    """θ(t) on [0, t_t] as a uniform cubic B-spline: ``ctrl`` (n+3,) rad, knot spacing ``dt`` s."""

    ctrl: np.ndarray
    dt: float

    @property
    def n_segments(self) -> int:
        return self.ctrl.size - 3

    @property
    def duration(self) -> float:
        """t_t, the release time [s]."""
        return self.n_segments * self.dt

    def evaluate(self, t):
        """θ, θ̇, θ̈ at times t [s] (clamped to the spline's span)."""
        return bspline.evaluate(self.ctrl, self.dt, np.clip(t, 0.0, self.duration))


@dataclass(frozen=True)
class Release:
    """The release state u = (θ_t, θ̇_t, r, t_f) and the release instant t_t."""

    theta: float
    theta_dot: float
    radius: float
    flight_time: float
    time: float


@dataclass(frozen=True)
class ConstraintReport:
    """One constraint at its tightest instant: e.g. M_A<0 with 0.4 mN m of slack at t = 0.18 s."""

    name: str
    group: str
    slack: float  # physical units of the group (N, N m, rad, rad/s, N m)
    normalised: float
    time: float  # s; NaN for the static rest before the motion

    def describe(self) -> str:
        when = "at rest before the motion" if np.isnan(self.time) else f"at t = {self.time:.3f} s"
        value, unit = display(self.group, self.slack)
        verb = "slack" if self.slack >= 0 else "violated by"
        return f"{self.name}: {verb} {abs(value):.3g} {unit} {when}"


def display(group: str, value: float) -> tuple[float, str]:
    return {
        "N": (value, "N"),
        "M_A": (value * 1e3, "mN·m"),
        "M_B": (value * 1e3, "mN·m"),
        "theta": (np.degrees(value), "°"),
        "theta_dot": (value, "rad/s"),
        "tau": (value, "N·m"),
    }[group]


@dataclass(frozen=True)
class Samples:
    """The dense verification grid, each (m,): t [s], θ [rad], θ̇ [rad/s], θ̈ [rad/s²], τ [N m], N [N], M_A, M_B [N m]."""

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    tau: np.ndarray
    N: np.ndarray
    M_A: np.ndarray
    M_B: np.ndarray


@dataclass(frozen=True)
class StartRecord:
    """One start of a multi-start solve (the spread of local optima, the paper's Fig. 5)."""

    objective: float
    converged: bool
    feasible: bool
    start_theta: float
    release_time: float
    iterations: int
    solve_time_s: float


@dataclass(frozen=True)
class SolverStats:
    solver: str
    starts: int = 0
    converged: int = 0
    feasible: int = 0
    iterations: int = 0
    solve_time_s: float = 0.0
    records: tuple[StartRecord, ...] = field(default=())


@dataclass(frozen=True)
class Optimality:
    """How far a plan's smallest normalised margin is from the best any motion could reach."""

    upper_bound: float  # from the release instant alone (see cell.plan.certificate)
    gap: float  # upper_bound − the plan's smallest margin (≥ 0)


@dataclass(frozen=True)
class StartSearch:
    """The objective as a function of the start angle, as evaluated by the search (sorted by θ_0)."""

    theta: tuple[float, ...]
    objective: tuple[float, ...]


@dataclass(frozen=True)
class PlanResult:
    """A plan for one goal z = (x, y, φ, ẏ).

    ``margins`` are the dense-grid slacks per group in physical units
    (positive when satisfied; for M_A the slack is −M_A), including the rest
    before the motion; ``margins_normalised`` the same over each group's scale.
    """

    status: PlanStatus
    method: str
    objective_name: str
    objective: float
    goal: np.ndarray
    reason: str | None = None
    release: Release | None = None
    start_theta: float | None = None
    trajectory: Trajectory | None = None
    margins: dict[str, float] | None = None
    margins_normalised: dict[str, float] | None = None
    binding: tuple[ConstraintReport, ...] = ()
    violated: tuple[ConstraintReport, ...] = ()
    samples: Samples | None = None
    stats: SolverStats = field(default_factory=lambda: SolverStats(solver="none"))
    certificate: Optimality | None = None
    start_search: StartSearch | None = None
    failure: PlanFailure | None = None  # why it is not feasible (None exactly when it is)

    def __post_init__(self) -> None:
        if (self.failure is None) != (self.status is PlanStatus.OPTIMAL) or (
                self.failure is not None and self.failure.status is not self.status):
            raise ValueError(f"a {self.status.value} plan cannot fail by {self.failure}")

    @property
    def feasible(self) -> bool:
        return self.status is PlanStatus.OPTIMAL

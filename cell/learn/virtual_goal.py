"""Learning control with a virtual goal (the paper's Section V, eqs 26–27).

The planner is given a virtual goal ẑ instead of the goal z_d; after each
throw the camera's measurement z^j moves it by the error:

    e^j = z_d − z^j                  (26)
    ẑ^{j+1} = ẑ^j + K e^j           (27),  K diagonal

and the arm replans for ẑ^{j+1}. Learning stops when the measured error is
under the tolerances and stays there for ``confirm_trials`` more throws
(which keep refining the virtual goal by eq 27), or after ``max_trials``. Two guards keep it sane: a
step whose virtual goal cannot be planned is halved (up to ``backtracks``
times), and a step after which the error grew halves the gain (down to 1/16).

The learner sees only the measurement. The truth an :class:`Observation` may
carry is recorded beside it for evaluation and never steers the learning.
Any planner (:class:`cell.plan.Planner`) and any thrower (:class:`Thrower`)
will do.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Protocol

import numpy as np

from cell.model import ThrowModel, wrap_angle
from cell.plan import PlanResult, Planner, plan


@dataclass(frozen=True)
class Tolerance:
    """When a throw counts as on target: the paper's 2.5 mm, 0.1° and 0.01 m/s by default."""

    position_m: float = 2.5e-3
    phi_rad: float = float(np.radians(0.1))
    ydot_mps: float = 0.01


@dataclass(frozen=True)
class GoalError:
    """e = z_d − z (φ wrapped to (−π, π]) and its norms as in the paper's Fig. 7."""

    vector: np.ndarray  # (4,) m, m, rad, m/s

    @classmethod
    def between(cls, goal, z) -> GoalError:
        e = np.asarray(goal, float) - np.asarray(z, float)
        e[2] = wrap_angle(e[2])
        return cls(e)

    @property
    def position_m(self) -> float:
        return float(np.hypot(self.vector[0], self.vector[1]))

    @property
    def phi_rad(self) -> float:
        return float(abs(self.vector[2]))

    @property
    def ydot_mps(self) -> float:
        return float(abs(self.vector[3]))

    def ratio(self, tol: Tolerance) -> float:
        """The largest of the three norms over its tolerance (≤ 1: on target)."""
        return max(self.position_m / tol.position_m, self.phi_rad / tol.phi_rad, self.ydot_mps / tol.ydot_mps)

    def within(self, tol: Tolerance) -> bool:
        return self.ratio(tol) <= 1.0


@dataclass(frozen=True, eq=False)
class Observation:
    """What one throw gave the learner.

    Attributes
    ----------
    ok : False when nothing usable was measured (then ``measured`` is NaN and ``reason`` says why).
    measured, measured_std : (4,) z = (x, y, φ, ẏ) from the camera and its standard error.
    true : (4,) the true z, for evaluation only (None when unknown, e.g. on hardware).
    grasp : the grasp state before release ("held", "slipped", "rolled_A", "rolled_B", "lifted").
    details : anything else worth reporting (JSON-ready values).
    """

    ok: bool
    measured: np.ndarray
    measured_std: np.ndarray
    true: np.ndarray | None
    grasp: str
    reason: str = ""
    details: Mapping = field(default_factory=lambda: MappingProxyType({}))


class Thrower(Protocol):
    """Executes a plan once (trial numbers from 1) and reports what the camera saw."""

    def __call__(self, plan: PlanResult, trial: int) -> Observation: ...


@dataclass(frozen=True)
class LearnOptions:
    """Learning settings.

    gain : diagonal of K in eq (27), for (x, y, φ, ẏ).
    max_trials : throws at most, confirmations included.
    confirm_trials : throws with the final virtual goal that must also be on target.
    backtracks : halvings of a step whose virtual goal the planner cannot reach.
    """

    gain: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    tolerance: Tolerance = Tolerance()
    max_trials: int = 10
    confirm_trials: int = 1
    backtracks: int = 3

    def __post_init__(self) -> None:
        if len(self.gain) != 4 or not all(0 < k <= 2 for k in self.gain):
            raise ValueError("gain must be four numbers in (0, 2]")
        if self.max_trials < 1 or self.confirm_trials < 0 or self.backtracks < 0:
            raise ValueError("max_trials >= 1, confirm_trials >= 0 and backtracks >= 0 are required")


@dataclass(frozen=True, eq=False)
class Trial:
    """One throw of the learning run (index from 1)."""

    index: int
    virtual_goal: np.ndarray
    plan: PlanResult
    observation: Observation | None
    error_measured: GoalError | None
    error_true: GoalError | None
    note: str = ""


@dataclass(frozen=True, eq=False)
class LearningRun:
    """All trials of learning one goal, and how it ended.

    ``trials_to_tolerance`` is the first trial from which every measured error
    is on target to the end of the run (None when the run did not converge).
    """

    goal: np.ndarray
    trials: tuple[Trial, ...]
    converged: bool
    trials_to_tolerance: int | None
    reason: str
    options: LearnOptions


def learn(
    model: ThrowModel,
    goal,
    thrower: Thrower,
    planner: Planner | None = None,
    options: LearnOptions = LearnOptions(),
) -> LearningRun:
    """Learn to throw ``model``'s part to ``goal`` z_d = (x, y, φ, ẏ) [m, m, rad, m/s]."""
    goal = np.asarray(goal, float)
    planner = planner or (lambda m, z: plan(m, z))
    tol = options.tolerance
    gain = np.asarray(options.gain, float)
    virtual = goal.copy()
    trials: list[Trial] = []
    on_target_since: int | None = None
    previous_ratio = np.inf
    step = np.zeros(4)
    for j in range(1, options.max_trials + 1):
        result = planner(model, virtual)
        note = "confirming" if on_target_since is not None else ""
        halvings = 0
        while not result.feasible and j > 1 and halvings < options.backtracks and np.any(step):
            step = step / 2
            virtual = virtual - step
            halvings += 1
            result = planner(model, virtual)
        if halvings:
            note = f"step halved {halvings}× (the virtual goal was out of reach)"
        if not result.feasible:
            trials.append(Trial(j, virtual.copy(), result, None, None, None, "plan failed"))
            where = "the goal" if j == 1 else "the virtual goal"
            return _end(goal, trials, False, None, f"cannot plan {where}: {result.reason}", options)
        obs = thrower(result, j)
        if not obs.ok:
            trials.append(Trial(j, virtual.copy(), result, obs, None, None, note))
            return _end(goal, trials, False, None, f"trial {j}: no measurement ({obs.reason})", options)
        e = GoalError.between(goal, obs.measured)
        e_true = None if obs.true is None else GoalError.between(goal, obs.true)
        ratio = e.ratio(tol)
        if ratio <= 1.0:
            on_target_since = on_target_since or j
            trials.append(Trial(j, virtual.copy(), result, obs, e, e_true, note or "on target"))
            if j - on_target_since >= options.confirm_trials:
                return _end(goal, trials, True, on_target_since, "on target", options)
        else:
            if on_target_since is not None:
                note = "left the target; learning again"
            on_target_since = None
            if ratio > previous_ratio and j > 1:
                gain = np.maximum(gain / 2, np.asarray(options.gain) / 16)
                note = (note + "; " if note else "") + "error grew: gain halved"
            trials.append(Trial(j, virtual.copy(), result, obs, e, e_true, note))
        previous_ratio = ratio
        # eq (27), also while confirming: each confirmation throw refines the goal a little more
        step = gain * e.vector
        virtual = virtual + step
    return _end(goal, trials, False, None, f"not on target after {options.max_trials} trials", options)


def _end(goal, trials, converged, since, reason, options) -> LearningRun:
    return LearningRun(goal, tuple(trials), converged, since if converged else None, reason, options)

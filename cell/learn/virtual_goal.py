"""Learning control with a virtual goal (the paper's Section V, eqs 26–27).

The planner is given a virtual goal ẑ instead of the goal z_d; after each
throw the camera's measurement z^j moves it by the error:

    e^j = z_d − z^j                  (26)
    ẑ^{j+1} = ẑ^j + K e^j           (27),  K diagonal

and the arm replans for ẑ^{j+1}. Learning stops when the measured error is
under the tolerances and stays there for ``confirm_trials`` more throws
(which keep refining the virtual goal by eq 27), or after ``max_trials``. Guards keep it sane,
and each leaves an :class:`~cell.learn.issues.Issue` on its trial:

- a step whose virtual goal cannot be planned is halved (up to ``backtracks``
  times); when it still cannot, learning stops ("cannot plan the virtual goal");
- a planner that raises or runs out of time is a failed plan with that reason
  (no step halving: the goal is not the problem), and learning stops;
- a step after which the error grew halves the gain (down to 1/16); when it grew
  on ``diverge_after`` trials in a row to ``diverge_factor`` × the best error
  so far, learning stops ("diverged: ..."); the caller keeps the best trial;
- a throw in which the part slipped, rolled or lifted on the arm before the
  release is *kept* for eq (27) — the camera measured where that plan really
  went, and in a repeatable plant dropping it would only replay the same plan —
  but it never counts as on target: an outcome that hangs on the grasp giving
  way is not a learned throw;
- a throw the camera could not measure ends learning ("no measurement").

The learner sees only the measurement. The truth an :class:`Observation` may
carry is recorded beside it for evaluation and never steers the learning.
Any planner (:class:`cell.plan.Planner`) and any thrower (:class:`Thrower`)
will do.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Protocol

import numpy as np

from cell.model import ThrowModel, wrap_angle
from cell.plan import PlanResult, Planner, plan
from cell.plan.planner import error_result, raised, timed_out

from .issues import (DIVERGED, NO_MEASUREMENT, PLAN_FAILED, PLANNER_ERROR, PLANNER_TIMEOUT, VIRTUAL_GOAL_UNREACHABLE,
                     Issue)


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
    issues : what the thrower saw go wrong (camera outliers, frames lost, the grasp lost).
    """

    ok: bool
    measured: np.ndarray
    measured_std: np.ndarray
    true: np.ndarray | None
    grasp: str
    reason: str = ""
    details: Mapping = field(default_factory=lambda: MappingProxyType({}))
    issues: tuple[Issue, ...] = ()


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
    diverge_after, diverge_factor : learning has diverged when the measured error grew on
        ``diverge_after`` trials in a row (each already halving the gain) and is ``diverge_factor``
        times the best so far: a plant that answers a step by missing further, again and again.
        (Noise near the target makes an error grow once; not twice in a row to double the best.)
    """

    gain: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    tolerance: Tolerance = Tolerance()
    max_trials: int = 10
    confirm_trials: int = 1
    backtracks: int = 3
    diverge_after: int = 2
    diverge_factor: float = 2.0

    def __post_init__(self) -> None:
        if len(self.gain) != 4 or not all(0 < k <= 2 for k in self.gain):
            raise ValueError("gain must be four numbers in (0, 2]")
        if self.max_trials < 1 or self.confirm_trials < 0 or self.backtracks < 0:
            raise ValueError("max_trials >= 1, confirm_trials >= 0 and backtracks >= 0 are required")
        if self.diverge_after < 1 or self.diverge_factor < 1:
            raise ValueError("diverge_after >= 1 and diverge_factor >= 1 are required")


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
    issues: tuple[Issue, ...] = ()

    @property
    def clean(self) -> bool:
        """Measured, with the part held on the arm until the release: a measurement the learner may count."""
        return self.error_measured is not None and self.observation.grasp == "held"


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

    @property
    def issues(self) -> list[tuple[int, Issue]]:
        """Every issue of every trial, as (trial index, issue), in order."""
        return [(t.index, i) for t in self.trials for i in t.issues]

    @property
    def diverged(self) -> bool:
        return self.reason.startswith(f"{DIVERGED}:")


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
    best_ratio, best_trial = np.inf, 0
    growth = 0  # trials in a row after which the measured error grew
    step = np.zeros(4)
    for j in range(1, options.max_trials + 1):
        result = _plan(planner, model, virtual)
        note = "confirming" if on_target_since is not None else ""
        issues: list[Issue] = []
        halvings = 0
        while not result.feasible and not _broken(result) and j > 1 and halvings < options.backtracks and np.any(step):
            step = step / 2
            virtual = virtual - step
            halvings += 1
            result = _plan(planner, model, virtual)
        if halvings:
            note = f"step halved {halvings}× (the virtual goal was out of reach)"
            issues.append(Issue(VIRTUAL_GOAL_UNREACHABLE, note if result.feasible else f"{note}, and still is"))
        if not result.feasible:
            issues.append(Issue(_plan_issue(result), result.reason or result.status.value))
            trials.append(Trial(j, virtual.copy(), result, None, None, None, _join(note if halvings else "", "plan failed"),
                                tuple(issues)))
            where = "the goal" if j == 1 else "the virtual goal"
            return _end(goal, trials, False, None, f"cannot plan {where}: {result.reason}", options)
        obs = thrower(result, j)
        issues.extend(obs.issues)
        e_true = None if obs.true is None or not np.all(np.isfinite(obs.true)) else GoalError.between(goal, obs.true)
        if not obs.ok:
            issues.append(Issue(NO_MEASUREMENT, obs.reason))
            trials.append(Trial(j, virtual.copy(), result, obs, None, e_true, note, tuple(issues)))
            return _end(goal, trials, False, None, f"trial {j}: no measurement ({obs.reason})", options)
        e = GoalError.between(goal, obs.measured)
        ratio = e.ratio(tol)
        held = obs.grasp == "held"
        lost = "" if held else f"grasp lost before release ({obs.grasp}): measured, not counted as on target"
        if ratio <= 1.0 and held:
            on_target_since = on_target_since or j
            growth = 0
            trials.append(Trial(j, virtual.copy(), result, obs, e, e_true, note or "on target", tuple(issues)))
            if j - on_target_since >= options.confirm_trials:
                return _end(goal, trials, True, on_target_since, "on target", options)
        else:
            if on_target_since is not None:
                note = "left the target; learning again"
            on_target_since = None
            grew = ratio > previous_ratio and j > 1
            growth = growth + 1 if grew else 0
            if grew:
                gain = np.maximum(gain / 2, np.asarray(options.gain) / 16)
                note = _join(note, "error grew: gain halved")
            trials.append(Trial(j, virtual.copy(), result, obs, e, e_true, _join(note, lost), tuple(issues)))
            if growth >= options.diverge_after and ratio >= options.diverge_factor * best_ratio:
                detail = (f"the measured error grew on {growth} trials in a row, to {ratio:.1f}× the tolerance "
                          f"(best {best_ratio:.1f}× at trial {best_trial})")
                trials[-1] = replace(trials[-1], issues=trials[-1].issues + (Issue(DIVERGED, detail),))
                return _end(goal, trials, False, None, f"{DIVERGED}: {detail}", options)
        previous_ratio = ratio
        if ratio < best_ratio:
            best_ratio, best_trial = ratio, j
        # eq (27), also while confirming: each confirmation throw refines the goal a little more
        step = gain * e.vector
        virtual = virtual + step
    reason = f"not on target after {options.max_trials} trials"
    lost = [t.index for t in trials if t.error_measured is not None and not t.clean]
    if lost:
        reason += f" (the grasp was lost in trial{'s' if len(lost) > 1 else ''} {', '.join(map(str, lost))})"
    return _end(goal, trials, False, None, reason, options)


def _plan(planner: Planner, model: ThrowModel, z: np.ndarray) -> PlanResult:
    """The planner's plan for ``z``; a planner that raises gives a failed plan naming the exception."""
    try:
        return planner(model, z)
    except Exception as err:  # noqa: BLE001 (whatever a planner does wrong is that trial's reason, not a crash)
        return error_result(z, err)


def _broken(result: PlanResult) -> bool:
    """The planner failed in itself (raised, out of time): a smaller step would not help."""
    return raised(result) or timed_out(result)


def _plan_issue(result: PlanResult) -> str:
    return PLANNER_ERROR if raised(result) else PLANNER_TIMEOUT if timed_out(result) else PLAN_FAILED


def _join(*parts: str) -> str:
    return "; ".join(p for p in parts if p)


def _end(goal, trials, converged, since, reason, options) -> LearningRun:
    return LearningRun(goal, tuple(trials), converged, since if converged else None, reason, options)

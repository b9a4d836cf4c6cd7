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
- eq (27) with K = I assumes the plant moves the landing one for one with the
  virtual goal. Where it answers more steeply — the floor job's nest
  floor_8[2]: a step of (2.5, 2.8) mm, 0.53° moved the landing by (5.0,
  5.5) mm, 1.04°, so every step overshot by as much as it corrected and the
  error flipped sign at the same size, trial after trial, never growing
  enough to halve the gain — the step is scaled by the plant's measured
  response along it (a secant, in units of the tolerance: how far the error
  moved over how far the virtual goal did): K ← K / ρ when ρ > 1, never above
  the configured gain nor below 1/16 of it (a plant answering less than one
  for one keeps the paper's gain: raising it on noise would overshoot);
- a throw in which the part slipped, rolled or lifted on the arm before the
  release is *kept* for eq (27) — the camera measured where that plan really
  went, and in a repeatable plant dropping it would only replay the same plan —
  but it never counts as on target: an outcome that hangs on the grasp giving
  way is not a learned throw; when the grasp gave way in ``grasp_lost_after``
  trials in a row, at different virtual goals, learning stops ("the grasp
  was lost ..."): no virtual goal learns a throw the plate does not hold
  (the floor job's two outermost nests: the part slid on the plate in every
  throw planned for them, at 11.8–12.3 rad/s, below θ̇_max);
- a throw the camera could not measure ends learning ("no measurement").

The learner sees only the measurement. The truth an :class:`Observation` may
carry is recorded beside it for evaluation and never steers the learning.
Any planner (:class:`cell.plan.Planner`) and any thrower (:class:`Thrower`)
will do.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from enum import Enum
from types import MappingProxyType
from typing import Protocol

import numpy as np

from cell.model import ThrowModel, wrap_angle
from cell.plan import Planner, PlanResult, plan
from cell.plan.planner import error_result
from cell.plan.result import PlanFailure

from .issues import DIVERGED, NO_MEASUREMENT, PLAN_FAILED, PLANNER_ERROR, PLANNER_TIMEOUT, VIRTUAL_GOAL_UNREACHABLE, Issue


@dataclass(frozen=True)
class TargetTolerance:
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

    def ratio(self, tol: TargetTolerance) -> float:
        """The largest of the three norms over its tolerance (≤ 1: on target)."""
        return max(self.position_m / tol.position_m, self.phi_rad / tol.phi_rad, self.ydot_mps / tol.ydot_mps)

    def within(self, tol: TargetTolerance) -> bool:
        return self.ratio(tol) <= 1.0


def tolerance_scale(tol: TargetTolerance) -> np.ndarray:
    """(4,) what one tolerance is per component of z (x and y share the position's norm)."""
    return np.array([tol.position_m / np.sqrt(2.0), tol.position_m / np.sqrt(2.0), tol.phi_rad, tol.ydot_mps])


def error_dict(e: GoalError | None) -> dict | None:
    """A goal error as JSON: {"position_mm", "phi_deg", "ydot_mps"} (the paper's Fig. 7 units); None for none."""
    if e is None:
        return None
    return {"position_mm": e.position_m * 1e3, "phi_deg": math.degrees(e.phi_rad), "ydot_mps": e.ydot_mps}


def state_dict(z) -> dict | None:
    """z = (x, y, φ, ẏ) as JSON: {"x", "y", "phi", "ydot"} (SI, radians); None when missing or not finite."""
    if z is None or not np.all(np.isfinite(z)):
        return None
    return {"x": float(z[0]), "y": float(z[1]), "phi": float(z[2]), "ydot": float(z[3])}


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
    confirm_within : a throw on target whose error is within this share of the tolerance (its
        :meth:`GoalError.ratio`) needs no confirming throw (0: every hit is confirmed). The caller sets it
        from how far confirmations have been seen to land (:mod:`cell.learn.teach`).
    backtracks : halvings of a step whose virtual goal the planner cannot reach.
    diverge_after, diverge_factor : learning has diverged when the measured error grew on
        ``diverge_after`` trials in a row (each already halving the gain) and is ``diverge_factor``
        times the best so far: a plant that answers a step by missing further, again and again.
        (Noise near the target makes an error grow once; not twice in a row to double the best.)
    """

    gain: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    tolerance: TargetTolerance = TargetTolerance()
    max_trials: int = 10
    confirm_trials: int = 1
    backtracks: int = 3
    diverge_after: int = 2
    diverge_factor: float = 2.0
    grasp_lost_after: int = 2  # trials in a row whose grasp gave way before learning stops
    secant_min_step: float = 1.0  # × the tolerance: a step smaller than this says too little of the plant to scale K
    confirm_within: float = 0.0  # a first throw on target within this share of the tolerance needs no confirmation

    def __post_init__(self) -> None:
        if len(self.gain) != 4 or not all(0 < k <= 2 for k in self.gain):
            raise ValueError("gain must be four numbers in (0, 2]")
        if self.max_trials < 1 or self.confirm_trials < 0 or self.backtracks < 0:
            raise ValueError("max_trials >= 1, confirm_trials >= 0 and backtracks >= 0 are required")
        if self.grasp_lost_after < 1:
            raise ValueError("grasp_lost_after >= 1 is required")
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


class StopReason(str, Enum):
    """Why learning stopped, as data (the run's ``reason`` says it in words)."""

    ON_TARGET = "on_target"  # on target, and confirmed
    CANNOT_PLAN = "cannot_plan"  # the goal, or a virtual goal even after halving the step, has no plan
    NO_MEASUREMENT = "no_measurement"  # the camera could not measure a throw
    DIVERGED = "diverged"  # the error grew trial after trial
    GRASP_LOST = "grasp_lost"  # the part slipped, rolled or lifted on the arm trial after trial
    MAX_TRIALS = "max_trials"  # not on target within the trials allowed


@dataclass(frozen=True, eq=False)
class LearningRun:
    """All trials of learning one goal, and how it ended.

    ``trials_to_tolerance`` is the first trial from which every measured error
    is on target to the end of the run (None when the run did not converge).
    """

    goal: np.ndarray
    trials: tuple[Trial, ...]
    stop: StopReason
    trials_to_tolerance: int | None
    reason: str
    options: LearnOptions

    @property
    def converged(self) -> bool:
        return self.stop is StopReason.ON_TARGET

    @property
    def diverged(self) -> bool:
        return self.stop is StopReason.DIVERGED

    @property
    def issues(self) -> list[tuple[int, Issue]]:
        """Every issue of every trial, as (trial index, issue), in order."""
        return [(t.index, i) for t in self.trials for i in t.issues]


def learn(
    model: ThrowModel,
    goal,
    thrower: Thrower,
    planner: Planner | None = None,
    options: LearnOptions = LearnOptions(),
    start=None,
) -> LearningRun:
    """Learn to throw ``model``'s part to ``goal`` z_d = (x, y, φ, ẏ) [m, m, rad, m/s].

    ``start``: the first virtual goal (None: the goal itself, as in the paper; e.g. a correction carried over
    from other goals, :mod:`cell.learn.carryover`).
    """
    learner = _Learner(model, np.asarray(goal, float), thrower, planner or (lambda m, z: plan(m, z)), options)
    if start is not None:
        learner.virtual = np.asarray(start, float).copy()
    return learner.run()


class _Learner:
    """One learning run, trial by trial: plan the virtual goal, throw, measure, judge, step (eq 27)."""

    def __init__(self, model: ThrowModel, goal: np.ndarray, thrower: Thrower, planner: Planner, options: LearnOptions):
        self.model, self.goal, self.thrower, self.planner, self.options = model, goal, thrower, planner, options
        self.gain = np.asarray(options.gain, float)
        self.virtual = goal.copy()
        self.step = np.zeros(4)
        self.step_gain = self.gain.copy()
        self.trials: list[Trial] = []
        self.on_target_since: int | None = None
        self.previous_ratio = np.inf
        self.best_ratio, self.best_trial = np.inf, 0
        self.growth = 0  # trials in a row after which the measured error grew
        self.lost = 0  # trials in a row whose grasp gave way
        self.last_error: np.ndarray | None = None  # the previous trial's measured error (4,), for the secant

    def run(self) -> LearningRun:
        for j in range(1, self.options.max_trials + 1):
            ended = self.trial(j)
            if ended is not None:
                return ended
        reason = f"not on target after {self.options.max_trials} trials"
        lost = [t.index for t in self.trials if t.error_measured is not None and not t.clean]
        if lost:
            reason += f" (the grasp was lost in trial{'s' if len(lost) > 1 else ''} {', '.join(map(str, lost))})"
        return self.end(StopReason.MAX_TRIALS, reason)

    def trial(self, j: int) -> LearningRun | None:
        """Trial ``j``: the run if it ends here, else None (and the virtual goal moved for the next)."""
        result, note, issues = self.plan_virtual_goal(j)
        if not result.feasible and j == 1 and not np.array_equal(self.virtual, self.goal) and not _broke(result):
            # a first virtual goal from elsewhere (a carried-over correction) out of reach: start from the goal
            self.virtual = self.goal.copy()
            result, note, issues = self.plan_virtual_goal(j)
            note = _join("the predicted first virtual goal was out of reach: from the goal", note)
        if not result.feasible:
            issues.append(Issue(_plan_issue(result), result.reason or result.status.value))
            self.trials.append(Trial(j, self.virtual.copy(), result, None, None, None, _join(note, "plan failed"), tuple(issues)))
            where = "the goal" if j == 1 else "the virtual goal"
            return self.end(StopReason.CANNOT_PLAN, f"cannot plan {where}: {result.reason}")
        note = note or ("confirming" if self.on_target_since is not None else "")
        obs = self.thrower(result, j)
        issues.extend(obs.issues)
        e_true = None if obs.true is None or not np.all(np.isfinite(obs.true)) else GoalError.between(self.goal, obs.true)
        if not obs.ok:
            issues.append(Issue(NO_MEASUREMENT, obs.reason))
            self.trials.append(Trial(j, self.virtual.copy(), result, obs, None, e_true, note, tuple(issues)))
            return self.end(StopReason.NO_MEASUREMENT, f"trial {j}: no measurement ({obs.reason})")
        e = GoalError.between(self.goal, obs.measured)
        ratio = e.ratio(self.options.tolerance)
        trial = Trial(j, self.virtual.copy(), result, obs, e, e_true, note, tuple(issues))
        ended = self.on_target(trial) if ratio <= 1.0 and obs.grasp == "held" else self.off_target(trial, ratio)
        if ended is not None:
            return ended
        self.previous_ratio = ratio
        if ratio < self.best_ratio:
            self.best_ratio, self.best_trial = ratio, j
        self.scale_gain_by_response(e.vector, trial.clean)
        # eq (27), also while confirming: each confirmation throw refines the goal a little more
        self.step, self.step_gain = self.gain * e.vector, self.gain.copy()
        self.virtual = self.virtual + self.step
        return None

    def scale_gain_by_response(self, error: np.ndarray, clean: bool) -> None:
        """K / ρ where the plant moved the landing ρ > 1 times as far as the last step moved the virtual goal."""
        previous, self.last_error = self.last_error, (error.copy() if clean else None)
        if previous is None or not clean:
            return
        scale = tolerance_scale(self.options.tolerance)
        step = self.step / scale  # the last step, in tolerances
        if np.linalg.norm(step) < self.options.secant_min_step:
            return
        rho = float((previous - error) / scale @ step / (step @ step))  # the landing's move along the step, per unit
        if rho > 1.0:  # from the gain that step was taken with (a halving for the error's growth is subsumed)
            floor = np.asarray(self.options.gain) / 16
            self.gain = np.clip(self.step_gain / rho, floor, np.asarray(self.options.gain))

    def plan_virtual_goal(self, j: int) -> tuple[PlanResult, str, list[Issue]]:
        """The plan of the virtual goal; a step whose virtual goal the planner cannot reach is halved (up to
        ``backtracks`` times; not for a planner that broke, nor on the first trial). (plan, note, issues)."""
        result = _plan(self.planner, self.model, self.virtual)
        halvings = 0
        while (not result.feasible and not _broke(result) and j > 1 and halvings < self.options.backtracks
               and np.any(self.step)):
            self.step = self.step / 2
            self.virtual = self.virtual - self.step
            halvings += 1
            result = _plan(self.planner, self.model, self.virtual)
        if not halvings:
            return result, "", []
        note = f"step halved {halvings}× (the virtual goal was out of reach)"
        return result, note, [Issue(VIRTUAL_GOAL_UNREACHABLE, note if result.feasible else f"{note}, and still is")]

    def on_target(self, trial: Trial) -> LearningRun | None:
        self.on_target_since = self.on_target_since or trial.index
        self.growth = self.lost = 0
        within = self.options.confirm_within
        sure = within > 0 and trial.index == self.on_target_since and trial.error_measured.ratio(self.options.tolerance) <= within
        note = trial.note or ("on target" + ("; well within: no confirmation needed" if sure else ""))
        self.trials.append(replace(trial, note=note))
        if sure or trial.index - self.on_target_since >= self.options.confirm_trials:
            return self.end(StopReason.ON_TARGET, "on target", since=self.on_target_since)
        return None

    def off_target(self, trial: Trial, ratio: float) -> LearningRun | None:
        """Off target (or on it with the grasp lost): the gain halves when the error grew; a stop when it diverged."""
        note = "left the target; learning again" if self.on_target_since is not None else trial.note
        self.on_target_since = None
        grew = ratio > self.previous_ratio and trial.index > 1
        self.growth = self.growth + 1 if grew else 0
        if grew:
            self.gain = np.maximum(self.gain / 2, np.asarray(self.options.gain) / 16)
            note = _join(note, "error grew: gain halved")
        grasp = trial.observation.grasp
        lost = "" if grasp == "held" else f"grasp lost before release ({grasp}): measured, not counted as on target"
        self.trials.append(replace(trial, note=_join(note, lost)))
        self.lost = self.lost + 1 if grasp != "held" else 0
        if self.lost >= self.options.grasp_lost_after:
            states = sorted({t.observation.grasp for t in self.trials[-self.lost:]})
            return self.end(StopReason.GRASP_LOST, f"the grasp was lost in {self.lost} trials in a row ({', '.join(states)}): "
                                                   "the part does not stay on the plate in the throws planned for this goal")
        if self.growth >= self.options.diverge_after and ratio >= self.options.diverge_factor * self.best_ratio:
            detail = (f"the measured error grew on {self.growth} trials in a row, to {ratio:.1f}× the tolerance "
                      f"(best {self.best_ratio:.1f}× at trial {self.best_trial})")
            self.trials[-1] = replace(self.trials[-1], issues=self.trials[-1].issues + (Issue(DIVERGED, detail),))
            return self.end(StopReason.DIVERGED, f"{DIVERGED}: {detail}")
        return None

    def end(self, stop: StopReason, reason: str, since: int | None = None) -> LearningRun:
        return LearningRun(self.goal, tuple(self.trials), stop, since, reason, self.options)


def _plan(planner: Planner, model: ThrowModel, z: np.ndarray) -> PlanResult:
    """The planner's plan for ``z``; a planner that raises gives a failed plan naming the exception."""
    try:
        return planner(model, z)
    except Exception as err:  # noqa: BLE001 (whatever a planner does wrong is that trial's reason, not a crash)
        return error_result(z, err)


def _broke(result: PlanResult) -> bool:
    """The planner failed in itself (raised, out of time): a smaller step would not help."""
    return result.failure is not None and result.failure.planner_broke


def _plan_issue(result: PlanResult) -> str:
    return {PlanFailure.RAISED: PLANNER_ERROR, PlanFailure.TIME_LIMIT: PLANNER_TIMEOUT}.get(result.failure, PLAN_FAILED)


def _join(*parts: str) -> str:
    return "; ".join(p for p in parts if p)

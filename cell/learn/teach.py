"""Teach a goal with what was learned at the goals before it: predict, then throw a trial only if needed.

For each goal in turn (a cell's teach phase), :func:`teach`

1. predicts the correction at the goal from the throws measured so far
   near it (:class:`~cell.learn.local_linear.LocalLinearModel`): the first
   virtual goal ẑ_0 = z_d + c̄(z_d) and how far its throw may land from z_d
   (σ, as far as the model's own predictions of the goals taught near this
   one, each left out in turn, say it can be trusted);
2. when enough goals have been taught (``min_goals``), the model has
   predicted enough goals near this one within tolerance when each was left
   out (``min_checked``: a model is not trusted on a side of the cell where
   it has not been checked — one nest on a new pallet tells the correction
   there, not how it changes to the next) and the prediction lands within
   ``placement`` at ``k_sigma`` σ in every component, throws no trial at
   all: the production throw plans ẑ_0;
3. else learns it as the paper does (:func:`~cell.learn.virtual_goal.learn`,
   eqs 26–27, the same tolerance and confirmation) — from ẑ_0 when the
   prediction is informative there (within ``start_ratio`` × ``placement``
   at ``k_sigma`` σ), else from z_d: a correction carried from a throw unlike
   this one would move a flight certified clear of the cell by centimetres
   (seen: the sorting demo's second throw, started from the first's
   correction, hit pallet_A) — the paper's per-goal learning is the fallback;
   started from an informative prediction, a first throw on target needs no
   confirming throw (the prediction is the second opinion the paper's
   confirmation asks for);
4. adds every clean measured trial to the model and fits its hyperparameters.

``placement`` is what a throw must hit to be placed (the caller derives it
from the landing tolerance), not the paper's 0.1° learning target: a
prediction is good enough when it would land the part, and the paper's
precision is what a trial, once thrown, still learns to.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .carryover import Prediction
from .local_linear import LocalLinearModel
from .virtual_goal import LearningRun, LearnOptions, TargetTolerance, learn


@dataclass(frozen=True)
class TeachOptions:
    """``learn``: the fallback's options; ``placement``, ``k_sigma``, ``min_goals``: when no trial is needed."""

    learn: LearnOptions = LearnOptions()
    placement: TargetTolerance = TargetTolerance(2.5e-3, float(np.radians(1.0)), 0.05)
    k_sigma: float = 2.0
    min_goals: int = 3
    min_checked: float = 2.0  # goals near this one (weighted) the model predicted within tolerance, left out
    start_ratio: float = 4.0
    repeat_records: int = 3  # confirming throws seen before a hit well within tolerance goes unconfirmed
    significance: float = 2.0  # σ beyond which an uncertain prediction's correction is started from (when certified)
    predict: bool = True  # False: every goal learned from z_d, as in the paper


@dataclass(frozen=True, eq=False)
class Teaching:
    """How a goal was taught: the prediction, the first virtual goal, and the learning run (None: no trial)."""

    goal: np.ndarray
    prediction: Prediction
    start: np.ndarray
    run: LearningRun | None
    plan: object = None  # the predicted virtual goal's plan when no trial was thrown (production throws it)
    started: str = "goal"  # where the first virtual goal came from: "prediction", "uncertain prediction", "goal"
    note: str = ""  # why an uncertain prediction was not started from (its flight not clear, out of reach)

    @property
    def skipped(self) -> bool:
        """No trial was thrown: the prediction was good enough."""
        return self.run is None

    @property
    def trials(self) -> int:
        return 0 if self.run is None else len(self.run.trials)


class Teacher:
    """The teach phase's memory: the correction model and how many goals it has taught."""

    def __init__(self, options: TeachOptions = TeachOptions(), model=None):
        """``model``: the correction's regression (``add``, ``fit``, ``predict``, ``points``; default a
        :class:`~cell.learn.local_linear.LocalLinearModel`, or a :class:`~cell.learn.carryover.CorrectionModel`)."""
        self.options = options
        self.model = model or LocalLinearModel(options.learn.tolerance)
        self.goals_taught = 0
        self.repeats: list[float] = []  # each confirming throw's error / the tolerance (GoalError.ratio)

    def predict(self, goal) -> Prediction:
        return self.model.predict(np.asarray(goal, float))

    def needs_trials(self, prediction: Prediction) -> bool:
        o = self.options
        return (not o.predict or self.goals_taught < o.min_goals or prediction.checked < o.min_checked
                or not prediction.within(o.placement, o.k_sigma))

    def informative(self, prediction: Prediction) -> bool:
        """The prediction says enough at this goal to start learning from it."""
        o = self.options
        return o.predict and prediction.points > 0 and prediction.ratio(o.placement, o.k_sigma) <= o.start_ratio

    def significant(self, prediction: Prediction) -> bool:
        """The predicted correction is beyond ``significance`` σ in some component: the goal's own plan would miss."""
        o = self.options
        return o.predict and prediction.points > 0 and bool(
            np.any(np.abs(prediction.mean) > o.significance * np.maximum(prediction.std, 1e-12)))

    def teach(self, model, goal, thrower, planner, certify=None) -> Teaching:
        """Teach ``goal`` (z_d, (4,)) with ``thrower`` and ``planner`` (as :func:`learn` takes them).

        ``certify``: plan → None when its planned flight clears the cell, else why not (None: no certifier, and no
        start from an uncertain prediction)."""
        z = np.asarray(goal, float)
        pred = self.predict(z)
        planner = _Remembered(planner)  # the start's plan, made to certify it, is the first trial's
        informative = self.informative(pred)
        start, started, note = (pred.virtual, "prediction", "") if informative else (z.copy(), "goal", "")
        skip = not self.needs_trials(pred)
        self.goals_taught += 1
        if skip:
            plan = planner(model, start)
            if plan.feasible:
                return Teaching(z, pred, start, None, plan, "prediction")
        if not informative and certify is not None and self.significant(pred):
            try:
                plan = planner(model, pred.virtual)
                note = f"out of reach ({plan.reason})" if not plan.feasible else certify(plan)
            except Exception as err:  # noqa: BLE001 (a planner that breaks here breaks the trial as it would)
                note = f"the planner failed: {err}"
            if not note:
                start, started = pred.virtual, "uncertain prediction"
        options = dataclasses.replace(self.options.learn, confirm_within=self.confirm_within())
        if informative:  # the prediction vouches for the first throw on target: no confirmation needed
            options = dataclasses.replace(options, confirm_trials=0)
        run = learn(model, z, thrower, planner, options, start=start)
        self.observe(run)
        return Teaching(z, pred, start, run, started=started, note=note or "")

    def confirm_within(self) -> float:
        """The share of the tolerance within which a hit needs no confirmation (0: every hit is confirmed)."""
        o = self.options
        if not o.predict or len(self.repeats) < o.repeat_records:  # the paper's learning confirms every hit
            return 0.0
        return max(0.0, 1.0 - o.k_sigma * float(np.sqrt(np.mean(np.square(self.repeats)))))

    def observe(self, run: LearningRun) -> None:
        """Every clean measured trial of ``run`` into the model, then a fit; how far each confirmation landed."""
        for t in run.trials:
            if t.clean:
                self.add(t.virtual_goal, t.observation.measured, t.observation.measured_std, goal=run.goal)
        tol = run.options.tolerance
        for hit, after in zip(run.trials, run.trials[1:]):
            if hit.clean and hit.error_measured.within(tol) and after.error_measured is not None:
                self.repeats.append(after.error_measured.ratio(tol) if after.clean else np.inf)
        self.model.fit()

    def add(self, virtual, measured, measured_std=None, goal=None) -> None:
        """One measured throw (a trial's, or a production throw's), thrown for ``goal``."""
        self.model.add(virtual, measured, measured_std, goal=goal)


class _Remembered:
    """A planner that returns the plan it made last for the same virtual goal (the start's, certified, is thrown)."""

    def __init__(self, planner):
        self.planner, self.last = planner, None

    def __call__(self, model, z):
        z = np.asarray(z, float)
        if self.last is not None and self.last[0] is model and np.array_equal(self.last[1], z):
            return self.last[2]
        plan = self.planner(model, z)
        self.last = (model, z.copy(), plan)
        return plan

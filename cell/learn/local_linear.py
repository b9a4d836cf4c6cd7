"""The correction over the goal as a locally weighted linear regression, and a calibration of its uncertainty.

What the virtual goal corrects changes smoothly with the release while the
arm throws the same way, and abruptly where it starts to throw another way:
a pallet on the other side of the arm is released with the arm swinging the
other way, in a third of the time, and its nests need a correction of
another size and direction (measured on the floor job of
``tools/bench_run.py``: left of the arm (−40, −14…+17) mm, 4–6°; right of it
(−27…+5, 50…87) mm, 9–16°, rising steeply between 0.8 and 1 m out and flat
beyond). A Gaussian process whose hyperparameters are shared by the whole
cell fits one regime and is sure of itself in the other
(:class:`~cell.learn.carryover.CorrectionModel`: 2σ 0.2–0.3 of the tolerance
against 85 mm misses). :class:`LocalLinearModel` predicts the correction at
a goal from the throws near it only: a linear fit of c = ẑ − z over z
weighted by a Gaussian of the scaled distance (``bandwidth``), with ridge
priors on the offset and the slopes, and a variance that grows with the
weighted residuals of the fit (Cleveland's loess with a Bayesian linear
model inside: Hastie, Tibshirani & Friedman, §6.1.1).

The bandwidth — and whether the fit is locally linear or locally constant
(``degrees``) — is chosen by leave-one-goal-out cross-validation (every throw
made for a goal left out together: repeated throws at one nest say little
about the next). A local slope extrapolates a trend one pitch on, and past a
steep rise it overshoots (the floor job 0.96 m out: +101 mm predicted from
the rise, +84 mm measured, where the nest before says +81); which of the two
predicts the cell's own held-out goals better is the data's call. The same
held-out predictions keep the variance honest
(:class:`Calibration`): each taught goal records how far the prediction from
the other goals was from its last throw's correction, in units of that
prediction's σ, and σ at a new goal is scaled by the root mean square of the
records near it (weighted by distance, shrunk to 1 with a prior of
``prior_n`` goals, never below ``floor``). A fit that is sure of itself where
the cell changes regime is told so by the goals there it could not predict,
and where the model has no record nearby σ stands as the fit says.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.model import wrap_angle

from .carryover import INPUT_SCALE, Prediction, ThrowPoints, tolerance_vector
from .virtual_goal import TargetTolerance


@dataclass(frozen=True)
class LocalLinearOptions:
    """bandwidths : the Gaussian weight's standard deviations to choose from, in units of ``INPUT_SCALE`` (0.35:
        ~0.1 m of goal, a pallet's nests; 2.8: the whole cell, a linear trend); :meth:`LocalLinearModel.fit` picks
        the one whose leave-one-goal-out predictions are best, ``bandwidth`` until there are ``select_after`` goals.
    offset_prior, slope_prior : × the tolerance — the ridge priors' standard deviations of the correction and of
        its slope per unit of ``INPUT_SCALE`` (weak: the data decide).
    noise_floor : × the tolerance — what a throw repeats to, beyond the camera's own error, per point.
    degrees : the local polynomial's degrees to choose from with the bandwidth (0: constant, 1: linear).
    """

    bandwidths: tuple[float, ...] = (0.25, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8)
    bandwidth: float = 0.7
    degrees: tuple[int, ...] = (0, 1)
    select_after: int = 3
    offset_prior: float = 20.0
    slope_prior: float = 20.0
    noise_floor: float = 0.3


class LocalLinearModel(ThrowPoints):
    """The correction c(z) = ẑ − z from every measured throw: a weighted local linear fit per component at each goal.

    The same interface as :class:`~cell.learn.carryover.CorrectionModel` (``add``, ``fit``, ``predict``, ``points``).
    """

    def __init__(self, tolerance: TargetTolerance = TargetTolerance(), options: LocalLinearOptions = LocalLinearOptions(),
                 calibration: CalibrationOptions | None = None):
        self.tol = tolerance_vector(tolerance)
        self.options = options
        self._init_points()
        self._group: list[int] = []
        self._groups: dict[tuple, int] = {}
        self.bandwidth = options.bandwidth
        self.degree = 1
        self.calibration = Calibration(calibration or CalibrationOptions())

    def add(self, virtual, measured, measured_std=None, goal=None) -> None:
        """A measured throw: planned for ``virtual``, measured at ``measured`` (with ``measured_std``, (4,) each),
        thrown for ``goal`` (what the bandwidth's cross-validation leaves out together; None: a goal of its own)."""
        if not self._add_throw(virtual, measured, measured_std):
            return
        key = (len(self._groups),) if goal is None else tuple(np.round(np.asarray(goal, float), 9))
        self._group.append(self._groups.setdefault(key, len(self._groups)))

    def fit(self) -> None:
        """The bandwidth whose leave-one-goal-out predictions of each goal's last throw are best (in tolerances)."""
        groups = sorted(set(self._group))
        if len(groups) < max(self.options.select_after, 2):
            return
        X, C, V, G = np.array(self._X), np.array(self._c), np.array(self._var), np.array(self._group)
        scores = []
        choices = [(h, d) for d in self.options.degrees for h in self.options.bandwidths]
        for h, d in choices:
            errors = []
            for g in groups:
                out = G == g
                last = np.flatnonzero(out)[-1]  # the goal's last throw: on target when its learning converged
                mean, _ = self._fit(X[~out] - X[last], C[~out], V[~out], h, d)
                errors.append(np.minimum(np.abs(mean - C[last]) / self.tol, 10.0))
            scores.append(float(np.mean(np.square(errors))))
        self.bandwidth, self.degree = choices[int(np.argmin(scores))]
        self.calibration = Calibration(self.calibration.options)
        for g in groups:  # how far off each goal's prediction is with the others only, in its own σ
            out = G == g
            last = np.flatnonzero(out)[-1]
            mean, std = self._fit(X[~out] - X[last], C[~out], V[~out], self.bandwidth, self.degree)
            error = mean - C[last]
            error[2] = wrap_angle(error[2])
            self.calibration.record(X[last] * INPUT_SCALE, error, std, bool(np.all(np.abs(error) <= self.tol)))

    def predict(self, goal) -> Prediction:
        """The correction at ``goal`` z_d (4,): the local fit's offset and its standard deviation."""
        g = np.asarray(goal, float)
        o = self.options
        if not self._X:
            return Prediction(g.copy(), np.zeros(4), o.offset_prior * self.tol, 0, 0.0)
        X = np.array(self._X) - self._input(g)  # (n, 4): about the goal, so the offset is the prediction
        mean, std = self._fit(X, np.array(self._c), np.array(self._var), self.bandwidth, self.degree)
        where = self._input(g) * INPUT_SCALE
        return Prediction(g.copy(), mean, std * self.calibration.factor(where), self.points, self.calibration.checked(where))

    def _fit(self, X: np.ndarray, C: np.ndarray, V: np.ndarray, h: float, degree: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """(mean, std) (4,) of the correction at the origin of ``X`` (n, 4), from the corrections ``C`` and their
        measurement variances ``V`` (n, 4), with the bandwidth ``h``, locally constant (``degree`` 0) or linear (1)."""
        o = self.options
        w = np.exp(-0.5 * np.sum(X**2, axis=1) / h**2)
        A = np.hstack([np.ones((len(X), 1)), X]) if degree else np.ones((len(X), 1))  # (n, 5) or (n, 1)
        n_eff = w.sum() ** 2 / max(np.sum(w**2), 1e-300)  # Kish's effective sample size
        mean, std = np.zeros(4), np.zeros(4)
        for i, t in enumerate(self.tol):
            prior = np.diag([(o.offset_prior * t) ** -2] + [(o.slope_prior * t) ** -2] * (A.shape[1] - 1))
            W = w / ((o.noise_floor * t) ** 2 + V[:, i])
            M_inv = np.linalg.inv(A.T @ (W[:, None] * A) + prior)
            beta = M_inv @ (A.T @ (W * C[:, i]))
            chi2 = float(np.sum(W * (C[:, i] - A @ beta) ** 2))
            scale = max(1.0, chi2 / max(n_eff - A.shape[1], 1.0))  # residuals beyond the noise widen σ
            mean[i], std[i] = beta[0], np.sqrt(M_inv[0, 0] * scale)
        return mean, std


@dataclass(frozen=True)
class CalibrationOptions:
    """prior_n : goals' worth of belief that σ is right; floor : the smallest factor σ is scaled by; reach : how far
    a goal's record counts, the standard deviation of a Gaussian weight in units of ``INPUT_SCALE`` (1: 0.3 m)."""

    prior_n: float = 2.0
    floor: float = 0.5
    reach: float = 1.0


class Calibration:
    """σ scaled per component by the RMS of the standardised errors of the predictions at the goals already taught
    near this one (weighted by distance, shrunk to 1 by ``prior_n``): a model that has been right nearby is
    believed more, one that has missed nearby less, and where it has no record σ stands as predicted."""

    def __init__(self, options: CalibrationOptions = CalibrationOptions()):
        self.options = options
        self._goals: list[np.ndarray] = []
        self._z: list[np.ndarray] = []
        self._within: list[bool] = []

    def _weights(self, goal) -> np.ndarray:
        d = np.array(self._goals) - np.asarray(goal, float)
        d[:, 2] = wrap_angle(d[:, 2])
        return np.exp(-0.5 * np.sum((d / INPUT_SCALE) ** 2, axis=1) / self.options.reach**2)

    def checked(self, goal) -> float:
        """How many goals near ``goal`` (weighted by distance) were predicted within tolerance when left out."""
        return float(self._weights(goal) @ np.array(self._within, float)) if self._z else 0.0

    def factor(self, goal) -> np.ndarray:
        """(4,) what σ at ``goal`` (4,) is multiplied by."""
        o = self.options
        if not self._z:
            return np.ones(4)
        w = self._weights(goal)
        z2 = w @ np.square(self._z)
        return np.maximum(np.sqrt((o.prior_n + z2) / (o.prior_n + w.sum())), o.floor)

    def record(self, goal, error, std, within: bool) -> None:
        """A prediction at ``goal`` that was ``error`` (4,) off with the standard deviation ``std`` (4,), ``within``
        the tolerance or not."""
        if np.all(np.asarray(std) > 0):
            self._goals.append(np.asarray(goal, float).copy())
            self._z.append(np.asarray(error, float) / std)
            self._within.append(within)

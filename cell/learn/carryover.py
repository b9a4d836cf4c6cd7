"""Learning that carries over from goal to goal: a goal's first virtual goal predicted from the throws made before.

The paper learns each goal from scratch (eqs 26–27, from ẑ = z_d). But what
the virtual goal corrects — the plant's lag, friction, mass and inertia
errors — changes smoothly with the release, and the release smoothly with
the goal: neighbouring nests of a pallet need nearly the same correction.
Every measured throw says which virtual goal sends the part to the state it
reached: the arm was planned for ẑ and the part went to z, so (with K = I,
the learner's own assumption that the plant shifts goals locally) the
correction at z is

    c(z) = ẑ − z.

:class:`CorrectionModel` regresses c over z = (x, y, φ, ẏ) with one
Gaussian process per component of c (a constant offset common to the cell
plus a squared-exponential kernel with a length scale per input, the
measurement's own variance on each point, and a nugget); its hyperparameters
maximise the marginal likelihood once there are enough points
(``fit_after``), before that they are the priors below. A goal's first
virtual goal is ẑ_0 = z_d + c̄(z_d), and the predictive standard deviation
says how far the first throw may land from z_d: the caller decides from it
whether a trial throw is needed at all (:meth:`Prediction.within`).

A small exact GP in numpy and scipy, not scikit-learn's: the four outputs
need their own length scales and the measurement variance per point (a
heteroscedastic noise scikit-learn takes only as a fixed ``alpha`` array
refitted per output), the data are a few hundred points at most, and it
keeps ``cell run`` free of a 40 MB dependency and its import time; the
marginal likelihood and its optimisation (L-BFGS-B over the log
hyperparameters, seeded starts) are the textbook ones (Rasmussen & Williams,
ch. 2 and 5), checked against a direct evaluation in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize

from cell.model import wrap_angle

from .virtual_goal import TargetTolerance, tolerance_scale

# what the inputs vary over in a cell: the prior length scales (and the unit the fit works in)
INPUT_SCALE = np.array([0.3, 0.3, 0.5, 1.0])  # m, m, rad, m/s
LENGTH_BOUNDS = (0.05, 20.0)  # in units of INPUT_SCALE
MAX_ITERATIONS = 60  # of L-BFGS-B per start (a warm start converges in far fewer)
REFIT_GROWTH = 1.25  # the hyperparameters are fitted again once the points have grown by this factor


tolerance_vector = tolerance_scale  # (4,) the learning tolerance per component of z: x and y share the position's norm


@dataclass(frozen=True)
class CarryOverOptions:
    """Priors and when to fit.

    offset_prior, trend_prior, spread_prior : × the tolerance per component — how large the correction common
        to the cell, its trend across it (per unit of ``INPUT_SCALE``) and its variation beyond the trend are
        believed to be before any fit (the paper's first throw misses by ~11 mm and 1.5°: many tolerances).
    nugget_prior : × the tolerance — what a throw repeats to beyond the camera's own error.
    fit_after : points before the hyperparameters are fitted.
    """

    offset_prior: float = 20.0
    trend_prior: float = 2.0
    spread_prior: float = 2.0
    nugget_prior: float = 0.05
    fit_after: int = 4
    starts: int = 2
    seed: int = 0


@dataclass(frozen=True)
class Prediction:
    """The predicted correction at a goal: ``virtual`` = z_d + mean, ``std`` (4,) its standard deviation, from ``points``;
    ``checked``: how many goals near this one (weighted by distance) the model predicted within tolerance when each
    was left out (inf: a model that does not say)."""

    goal: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    points: int
    checked: float = float("inf")

    @property
    def virtual(self) -> np.ndarray:
        return self.goal + self.mean

    def ratio(self, tol: TargetTolerance, k: float = 2.0) -> float:
        """The largest k σ over its tolerance: ≤ 1 when the first throw lands within tolerance at k σ."""
        return float(np.max(k * self.std / tolerance_vector(tol)))

    def within(self, tol: TargetTolerance, k: float = 2.0) -> bool:
        return self.points > 0 and self.ratio(tol, k) <= 1.0


def scaled_input(z, phi_ref: float | None) -> tuple[np.ndarray, float]:
    """(z / INPUT_SCALE with φ on the branch within ±π of ``phi_ref``, the reference: ``phi_ref``, or z's own φ if None)."""
    z = np.asarray(z, float).copy()
    ref = float(z[2]) if phi_ref is None else phi_ref
    z[2] = ref + wrap_angle(z[2] - ref)
    return z / INPUT_SCALE, ref


def measured_correction(virtual, measured, measured_std=None):
    """(z, c = ẑ − z with φ wrapped, the measurement's variance) (4,) each of a measured throw; None when not finite."""
    v, z = np.asarray(virtual, float), np.asarray(measured, float)
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(z))):
        return None
    c = v - z
    c[2] = wrap_angle(c[2])
    std = np.zeros(4) if measured_std is None else np.nan_to_num(np.asarray(measured_std, float), nan=0.0)
    return z, c, std**2


class ThrowPoints:
    """The measured throws a carry-over model learns from: inputs ``_X`` (scaled goals, φ on one branch about the
    first point's: goals 350° and 10° are 20° apart, not 340°), corrections ``_c`` and their measurements'
    variances ``_var``, (4,) each."""

    def _init_points(self) -> None:
        self._phi_ref: float | None = None
        self._X: list[np.ndarray] = []
        self._c: list[np.ndarray] = []
        self._var: list[np.ndarray] = []

    @property
    def points(self) -> int:
        return len(self._X)

    def _input(self, z: np.ndarray) -> np.ndarray:
        x, self._phi_ref = scaled_input(z, self._phi_ref)
        return x

    def _add_throw(self, virtual, measured, measured_std=None) -> bool:
        """Take a measured throw's point; False (nothing taken) when it has no finite measurement."""
        throw = measured_correction(virtual, measured, measured_std)
        if throw is None:
            return False
        z, c, var = throw
        self._X.append(self._input(z))
        self._c.append(c)
        self._var.append(var)
        return True


class _GP:
    """One component: y = f(x) + ε with f ~ GP(0, k), ε ~ N(0, σ_i² + n²) and

        k(x, x') = c² + w² (x − x̄)·(x' − x̄) + s² exp(−½ Σ_i ((x_i − x'_i) / ℓ_i)²):

    a constant offset common to the cell (prior c), a linear trend across it (prior w, x̄ the data's mean: the
    corrections drift steadily along a row of pallets, and a trend extrapolates to the next nest where a
    squared exponential alone falls back to the mean), and what varies smoothly beyond that (s, ℓ).
    Hyperparameters θ = log (w, s, ℓ_1..4, n); c stays at its prior.
    """

    N_PARAMS = 7

    def __init__(self, offset: float, trend: float, spread: float, lengths: np.ndarray, nugget: float):
        self.offset = offset
        self.params = np.log(np.concatenate([[trend, spread], np.asarray(lengths, float), [nugget]]))
        self.X = np.zeros((0, 4))
        self.y = np.zeros(0)
        self.var = np.zeros(0)
        self.centre = np.zeros(4)
        self._chol = None
        self._alpha = None

    def _parts(self, A, B, params):
        """(linear term, squared-exponential term, the squared scaled differences per input) of k(A, B)."""
        w, s, ell = np.exp(params[0]), np.exp(params[1]), np.exp(params[2:6])
        lin = w**2 * (A - self.centre) @ (B - self.centre).T
        d2 = ((A[:, None, :] - B[None, :, :]) / ell) ** 2
        se = s**2 * np.exp(-0.5 * d2.sum(axis=-1))
        return lin, se, d2

    def kernel(self, A, B, params=None) -> np.ndarray:
        lin, se, _ = self._parts(A, B, self.params if params is None else params)
        return self.offset**2 + lin + se

    def set_data(self, X: np.ndarray, y: np.ndarray, var: np.ndarray) -> None:
        self.X, self.y, self.var = X, y, var
        self.centre = X.mean(axis=0) if X.size else np.zeros(4)
        self._factor()

    def _factor(self) -> None:
        if not self.y.size:
            self._chol = self._alpha = None
            return
        K = self.kernel(self.X, self.X) + np.diag(self.var + np.exp(2 * self.params[6]))
        self._chol = linalg.cho_factor(K, lower=True)
        self._alpha = linalg.cho_solve(self._chol, self.y)

    def predict(self, x: np.ndarray) -> tuple[float, float]:
        """(mean, standard deviation) of f at x (4,) — the noise-free correction."""
        prior = float(self.kernel(x[None, :], x[None, :])[0, 0])
        if self._chol is None:
            return 0.0, float(np.sqrt(prior))
        k = self.kernel(x[None, :], self.X)[0]
        v = linalg.cho_solve(self._chol, k)
        return float(k @ self._alpha), float(np.sqrt(max(prior - k @ v, 0.0)))

    def objective(self, params: np.ndarray) -> tuple[float, np.ndarray]:
        """(−log p(y | X, θ), its gradient over θ) — Rasmussen & Williams eqs (2.30), (5.9)."""
        lin, se, d2 = self._parts(self.X, self.X, params)
        nug2 = np.exp(2 * params[6])
        K = self.offset**2 + lin + se + np.diag(self.var + nug2)
        try:
            c = linalg.cho_factor(K, lower=True)
        except linalg.LinAlgError:
            return 1e30, np.zeros(self.N_PARAMS)
        alpha = linalg.cho_solve(c, self.y)
        value = 0.5 * self.y @ alpha + np.sum(np.log(np.diag(c[0]))) + 0.5 * self.y.size * np.log(2 * np.pi)
        inner = linalg.cho_solve(c, np.eye(self.y.size)) - np.outer(alpha, alpha)  # K⁻¹ − α αᵀ
        dK = [2 * lin, 2 * se] + [se * d2[:, :, i] for i in range(4)] + [2 * nug2 * np.eye(self.y.size)]
        grad = np.array([0.5 * np.sum(inner * d) for d in dK])
        return float(value), grad

    def fit(self, rng: np.random.Generator, starts: int, bounds: np.ndarray) -> None:
        """The hyperparameters that maximise the marginal likelihood: L-BFGS-B from the current ones and seeded starts."""
        lo, hi = bounds[:, 0], bounds[:, 1]
        x0 = np.clip(self.params, lo, hi)
        best = (self.objective(x0)[0], x0)
        for k in range(starts):
            start = x0 if k == 0 else rng.uniform(lo, hi)
            res = optimize.minimize(self.objective, start, jac=True, method="L-BFGS-B", bounds=bounds,
                                    options={"maxiter": MAX_ITERATIONS})
            if res.fun < best[0]:
                best = (float(res.fun), res.x)
        self.params = best[1]
        self._factor()


class CorrectionModel(ThrowPoints):
    """The correction c(z) = ẑ − z learned from every measured throw, one GP per component."""

    def __init__(self, tolerance: TargetTolerance = TargetTolerance(), options: CarryOverOptions = CarryOverOptions()):
        self.tol = tolerance_vector(tolerance)
        self.options = options
        self._gps = [_GP(options.offset_prior * t, options.trend_prior * t, options.spread_prior * t, np.ones(4),
                         options.nugget_prior * t) for t in self.tol]
        self._init_points()
        self._rng = np.random.default_rng(options.seed)
        self._fitted_at = 0  # points at the last fit

    def add(self, virtual, measured, measured_std=None, goal=None) -> None:
        """A measured throw: planned for ``virtual``, measured at ``measured`` (with ``measured_std``, (4,) each);
        ``goal``, what it was thrown for, is not used (the interface of :class:`~cell.learn.local_linear.LocalLinearModel`).

        The prediction takes it at once; the hyperparameters are fitted again by :meth:`fit`.
        """
        if self._add_throw(virtual, measured, measured_std):
            self._set_data()

    def _set_data(self) -> None:
        X, C, V = np.array(self._X), np.array(self._c), np.array(self._var)
        for i, gp in enumerate(self._gps):
            gp.set_data(X, C[:, i], V[:, i])

    def fit(self) -> None:
        """Fit the hyperparameters to the points so far: from ``fit_after`` points on (before that, the priors), again
        each time the points have grown by ``REFIT_GROWTH`` (a warm start; every fit costs O(n³) per evaluation)."""
        if self.points < self.options.fit_after or (self._fitted_at and self.points < REFIT_GROWTH * self._fitted_at):
            return
        starts = self.options.starts if not self._fitted_at else 1
        self._fitted_at = self.points
        for i, gp in enumerate(self._gps):
            t = self.tol[i]
            bounds = np.log(np.array([[1e-3 * t, 50.0 * t], [0.05 * t, 50.0 * t]] + [LENGTH_BOUNDS] * 4
                                     + [[1e-3 * t, 2.0 * t]]))
            gp.fit(self._rng, starts, bounds)

    def predict(self, goal) -> Prediction:
        """The correction at ``goal`` z_d (4,): its mean, standard deviation and the points it rests on."""
        g = np.asarray(goal, float)
        x = self._input(g) if self._phi_ref is not None else g / INPUT_SCALE
        out = [gp.predict(x) for gp in self._gps]
        return Prediction(g.copy(), np.array([m for m, _ in out]), np.array([s for _, s in out]), self.points)

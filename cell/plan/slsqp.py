"""SLSQP (Kraft's sequential least squares programming) through scipy's own C core, without importing scipy.optimize.

``scipy.optimize`` imports scipy.sparse, scipy.linalg, its LP solvers and more, ~0.4 s of a fresh ``cell plan``
whose plan polishes one B-spline with SLSQP. The algorithm itself is scipy's C translation of Kraft's code,
``scipy.optimize._slsqplib`` (scipy ≥ 1.16), an extension module that needs only numpy: it is loaded here from
scipy's folder, and :func:`minimize_slsqp` is the driver loop of ``scipy.optimize.minimize(method="SLSQP")``
(``_minimize_slsqp`` of scipy 1.16–1.17) for the case the planners use — an objective that returns its gradient,
one equality and one inequality constraint with their Jacobians, finite bounds (not every variable fixed). It hands the C
core the same arrays in the same order, so the iterates are scipy's bit for bit (``tests/test_fast_paths.py``
compares the two). Any other case, another scipy, or a core that cannot be loaded goes to scipy.optimize itself.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

PORTED = ((1, 16), (1, 17))  # the scipy versions whose _minimize_slsqp this driver is

EXIT_MODES = {-1: "Gradient evaluation required (g & a)", 0: "Optimization terminated successfully",
              1: "Function evaluation required (f & c)", 2: "More equality constraints than independent variables",
              3: "More than 3*n iterations in LSQ subproblem", 4: "Inequality constraints incompatible",
              5: "Singular matrix E in LSQ subproblem", 6: "Singular matrix C in LSQ subproblem",
              7: "Rank-deficient equality constraint subproblem HFTI",
              8: "Positive directional derivative for linesearch", 9: "Iteration limit reached"}


@dataclass(frozen=True)
class SLSQPResult:
    """What the planners read of an SLSQP solve (the names of scipy's ``OptimizeResult``)."""

    x: np.ndarray
    fun: float
    status: int
    nit: int
    message: str

    @property
    def success(self) -> bool:
        return self.status == 0


@lru_cache(maxsize=1)
def _core():
    """scipy's ``_slsqplib.slsqp`` loaded from its file without scipy.optimize, and a control of the BLAS it calls
    (:func:`_one_blas_thread`); None when that cannot be."""
    import importlib.machinery
    import importlib.util

    spec = importlib.util.find_spec("scipy")
    if spec is None or not spec.origin:
        return None
    folder = os.path.dirname(spec.origin)
    if _version(os.path.dirname(folder)) not in PORTED:
        return None
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = os.path.join(folder, "optimize", "_slsqplib" + suffix)
        if os.path.isfile(path):
            try:
                loader = importlib.machinery.ExtensionFileLoader("_slsqplib", path)
                module = importlib.util.module_from_spec(importlib.util.spec_from_file_location("_slsqplib", path,
                                                                                             loader=loader))
                loader.exec_module(module)
                return module.slsqp, _one_blas_thread()
            except (ImportError, AttributeError, OSError):
                return None
    return None


def _one_blas_thread():
    """A context that runs the BLAS libraries loaded now (scipy's among them) on one thread, restored after.

    :func:`cell.blas.one_blas_thread` limits the libraries loaded when it is entered; scipy's OpenBLAS is loaded
    here, later, and would run SLSQP's small dense algebra on every core (measured: 2–4× the CPU of a plan on a
    busy 2-core machine). The controller is made once (listing the libraries takes ~2 ms); each limit ~60 µs.
    """
    import contextlib

    if os.environ.get("OPENBLAS_NUM_THREADS") == "1":  # set before any BLAS was loaded (cell.cli): one thread already
        return contextlib.nullcontext
    from threadpoolctl import ThreadpoolController

    controller = ThreadpoolController().select(user_api="blas")
    return lambda: controller.limit(limits=1, user_api="blas")


def _version(site: str) -> tuple[int, int] | None:
    """(major, minor) of the scipy installed in ``site``, from its metadata folder's name."""
    try:
        names = [n for n in os.listdir(site) if n.startswith("scipy-") and n.endswith(".dist-info")]
    except OSError:
        return None
    if len(names) != 1:
        return None
    try:
        major, minor = names[0][len("scipy-"):].split(".")[:2]
        return int(major), int(minor)
    except ValueError:
        return None


def minimize_slsqp(fun, x0, bounds, eq, eq_jac, ineq, ineq_jac, maxiter: int, ftol: float) -> SLSQPResult:
    """``scipy.optimize.minimize(fun, x0, jac=True, method="SLSQP", bounds=bounds, constraints=[eq, ineq],
    options={"maxiter": maxiter, "ftol": ftol})``, bit for bit.

    Parameters
    ----------
    fun : x ↦ (f, ∇f).
    x0 : (n,) float — the start.
    bounds : n pairs (lo, hi), finite, lo ≤ hi, not all equal.
    eq, eq_jac, ineq, ineq_jac : x ↦ (m_e,), (m_e, n), (m_i,), (m_i, n): equalities = 0, inequalities ≥ 0.
    """
    core = _core()
    lb, ub = (np.array([float(b[k]) for b in bounds]) for k in (0, 1))
    if core is None or not (np.isfinite(lb).all() and np.isfinite(ub).all() and (lb <= ub).all()) or (lb == ub).all():
        return _scipy(fun, x0, bounds, eq, eq_jac, ineq, ineq_jac, maxiter, ftol)
    slsqp, one_blas_thread = core
    with one_blas_thread():
        return _solve(slsqp, fun, x0, lb, ub, eq, eq_jac, ineq, ineq_jac, maxiter, ftol)


def _solve(slsqp, fun, x0, lb, ub, eq, eq_jac, ineq, ineq_jac, maxiter, ftol) -> SLSQPResult:
    """The driver loop of scipy's ``_minimize_slsqp`` (finite bounds, analytic Jacobians, no callback)."""
    x = np.clip(np.asarray(x0, dtype=float).reshape(-1), lb, ub)
    memo = _Memo(fun)
    meq, mieq = len(np.atleast_1d(eq(x))), len(np.atleast_1d(ineq(x)))
    m, n = meq + mieq, len(x)
    state = {"acc": ftol, "alpha": 0.0, "f0": 0.0, "gs": 0.0, "h1": 0.0, "h2": 0.0, "h3": 0.0, "h4": 0.0, "t": 0.0,
             "t0": 0.0, "tol": 10.0 * ftol, "exact": 0, "inconsistent": 0, "reset": 0, "iter": 0,
             "itermax": int(maxiter), "line": 0, "m": m, "meq": meq, "mode": 0, "n": n}
    indices = np.zeros([max(m + 2 * n + 2, 1)], dtype=np.int32)
    size = n * (n + 1) // 2 + 3 * m * n - (m + 5 * n + 7) * meq + 9 * m + 8 * n * n + 35 * n + meq * meq + 28
    if mieq == 0:
        size += 2 * n * (n + 1)
    buffer = np.zeros(max(size, 1), dtype=np.float64)
    fx, g = memo.value(x), memo.gradient(x)
    mult = np.zeros([max(1, m + 2 * n + 2)], dtype=np.float64)
    C = np.zeros([max(1, m), n], dtype=np.float64, order="F")
    d = np.zeros([max(1, m)], dtype=np.float64)

    def constraints():
        d[:meq], d[meq:m] = np.atleast_1d(eq(x)).ravel(), np.atleast_1d(ineq(x)).ravel()

    def normals():
        C[:meq, :], C[meq:m, :] = np.atleast_2d(eq_jac(x)), np.atleast_2d(ineq_jac(x))

    normals()
    constraints()
    while True:
        slsqp(state, fx, g, C, d, x, mult, lb, ub, buffer, indices)
        if state["mode"] == 1:
            fx = memo.value(x)
            constraints()
        if state["mode"] == -1:
            g = memo.gradient(x)
            normals()
        if abs(state["mode"]) != 1:
            break
    return SLSQPResult(x, float(fx), int(state["mode"]), int(state["iter"]), EXIT_MODES[state["mode"]])


class _Memo:
    """The objective and its gradient at the last point asked for (scipy's ScalarFunction and MemoizeJac: the
    function is called on a copy of x, once per point)."""

    def __init__(self, fun):
        self.fun, self.x, self.f, self.g = fun, None, None, None

    def _at(self, x):
        if self.x is None or not np.array_equal(x, self.x):
            self.x = np.array(x, float)
            f, g = self.fun(np.copy(x))
            self.f = f if np.isscalar(f) else np.asarray(f).item()
            self.g = np.atleast_1d(g)

    def value(self, x):
        self._at(x)
        return self.f

    def gradient(self, x):
        self._at(x)
        return self.g


def _scipy(fun, x0, bounds, eq, eq_jac, ineq, ineq_jac, maxiter, ftol) -> SLSQPResult:
    from scipy.optimize import minimize

    res = minimize(fun, x0, jac=True, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "eq", "fun": eq, "jac": eq_jac}, {"type": "ineq", "fun": ineq, "jac": ineq_jac}],
                   options={"maxiter": maxiter, "ftol": ftol})
    return SLSQPResult(res.x, float(res.fun), int(res.status), int(res.nit), str(res.message))

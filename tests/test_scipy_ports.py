"""The plan path's own SLSQP driver, Brent minimiser, brentq and CSC layout give scipy's results bit for bit.

They exist so that a fresh ``cell plan`` imports neither scipy.optimize nor scipy.sparse (tests/test_startup.py);
the truth they are held to is scipy itself, called on the same problems the planners pose.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import optimize, sparse
from threadpoolctl import threadpool_limits

from cell.model import scalar
from cell.plan import ConvexOptions, plan_convex, slsqp, sqp
from cell.plan.nlp import NLPOptions
from cell.plan.phase_plane_lp import csc_order
from cell.plan.sqp import SQPOptions, plan_sqp

GOALS = [(0.0, 0.4, np.radians(150), 0.0), (0.1, 0.35, np.radians(120), -0.5), (-0.1, 0.5, np.radians(200), 0.3)]


@pytest.mark.slow  # three plans and two SQP multi-starts, each SLSQP solve twice
def test_the_slsqp_driver_is_scipys_bit_for_bit(model, monkeypatch):
    assert slsqp._core() is not None  # the C core loads: the port, not the fallback, is what is compared
    compared = []
    ours = slsqp.minimize_slsqp

    def both(fun, x0, bounds, eq, eq_jac, ineq, ineq_jac, maxiter, ftol):
        a = ours(fun, x0, bounds, eq, eq_jac, ineq, ineq_jac, maxiter, ftol)
        with warnings.catch_warnings(), threadpool_limits(limits=1, user_api="blas"):  # as the port runs it
            warnings.simplefilter("ignore", RuntimeWarning)
            b = optimize.minimize(fun, x0, jac=True, method="SLSQP", bounds=bounds,
                                  constraints=[{"type": "eq", "fun": eq, "jac": eq_jac},
                                               {"type": "ineq", "fun": ineq, "jac": ineq_jac}],
                                  options={"maxiter": maxiter, "ftol": ftol})
        compared.append((np.array_equal(a.x, b.x), a.status == b.status, a.nit == b.nit, a.fun == b.fun))
        return a

    monkeypatch.setattr(sqp, "minimize_slsqp", both)
    for goal in GOALS:
        plan_convex(model, np.array(goal), ConvexOptions())  # the B-spline polish
    plan_sqp(model, np.array(GOALS[0]), SQPOptions(starts=3))  # random starts, exchange rounds
    plan_sqp(model, np.array(GOALS[0]), SQPOptions(starts=2, nlp=NLPOptions(objective="paper")))  # a fixed bound
    assert len(compared) >= 10 and all(all(c) for c in compared), compared


@pytest.mark.slow  # 60 flight inverses and a plan, every search twice
def test_brents_minimiser_and_brentq_are_scipys_bit_for_bit(model, monkeypatch):
    from cell.model import flight
    from cell.plan import convex

    counts = {"min": 0, "root": 0}

    def minimum(func, bounds, xatol=1e-5, maxiter=500):
        a = scalar.minimize_bounded(func, bounds, xatol, maxiter)
        b = optimize.minimize_scalar(func, bounds=bounds, method="bounded", options={"xatol": xatol, "maxiter": maxiter})
        assert (a.x, a.nfev, a.status) == (b.x, b.nfev, b.status) and (a.fun == b.fun or math.isnan(a.fun))
        counts["min"] += 1
        return a

    def root(f, a, b, args=(), xtol=2e-12, rtol=8.881784197001252e-16, maxiter=100):
        results = []
        for solver in (scalar.brentq, optimize.brentq):
            try:
                results.append(solver(f, a, b, args, xtol, rtol, maxiter))
            except (ValueError, RuntimeError) as e:
                results.append(type(e))
        assert results[0] == results[1], results
        counts["root"] += 1
        if isinstance(results[0], type):
            raise results[0]("as scipy's")
        return results[0]

    monkeypatch.setattr(flight, "minimize_bounded", minimum)
    monkeypatch.setattr(flight, "brentq", root)
    monkeypatch.setattr(convex, "minimize_bounded", minimum)
    rng = np.random.default_rng(7)
    for _ in range(60):  # the flight inverse's scans, refinements and close pairs
        model.releases(np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.5), rng.uniform(0, 2 * np.pi),
                                       rng.uniform(-3.0, 1.5)]))
    plan_convex(model, np.array(GOALS[1]), ConvexOptions())  # the start-angle search
    assert counts["min"] >= 5 and counts["root"] >= 50, counts
    # and on closed forms, with the edge cases: a root at an end, no sign change, a flat minimum, maxiter
    for f, lo, hi in ((math.cos, 0.0, 3.0), (lambda t: t ** 3 - 2 * t - 5, 2.0, 3.0), (lambda t: t, 0.0, 1.0),
                      (lambda t: t * t + 1, -1.0, 1.0)):
        root(lambda t, *_: f(t), lo, hi, xtol=1e-14, rtol=1e-14) if f(lo) * f(hi) <= 0 else pytest.raises(
            ValueError, root, lambda t, *_: f(t), lo, hi)
        minimum(f, (lo, hi), xatol=1e-13)
        minimum(f, (lo, hi), xatol=1e-3, maxiter=3)
    minimum(lambda t: abs(t - 0.3) ** 0.5, (0.0, 1.0))


def test_the_lp_csc_layout_is_scipys(rng=np.random.default_rng(3)):
    for _ in range(20):
        m, n = rng.integers(1, 30, size=2)
        cells = rng.choice(m * n, size=rng.integers(1, m * n + 1), replace=False)
        rows, cols = cells // n, cells % n
        order, indices, indptr = csc_order(rows, cols, (m, n))
        csc = sparse.coo_matrix((np.arange(1, len(rows) + 1, dtype=float), (rows, cols)), shape=(m, n)).tocsc()
        csc.sort_indices()
        assert np.array_equal(order, csc.data.astype(int) - 1)
        assert np.array_equal(indices, csc.indices) and np.array_equal(indptr, csc.indptr)
    with pytest.raises(ValueError):
        csc_order([0, 0], [1, 1], (2, 2))

"""Brent's bounded scalar minimisation and Brent's root finder, as scipy has them, without importing scipy.optimize.

The flight inverse and the planner's start-angle search call ``scipy.optimize.minimize_scalar(method="bounded")``
and ``scipy.optimize.brentq`` on functions of one variable. Importing scipy.optimize costs ~0.4 s of a fresh
``cell plan`` (scipy.sparse, scipy.linalg and its LP solvers come with it), more than the plan itself; these
two routines are a few dozen lines each. :func:`minimize_bounded` is ``scipy.optimize._minimize_scalar_bounded``
(fminbound) step for step, :func:`brentq` the C ``brentq`` of ``scipy/optimize/Zeros/brentq.c`` with its Python
wrapper's checks: the same arithmetic in the same order, so the same iterates and results, bit for bit
(``tests/test_fast_paths.py`` compares them with scipy's on the functions they are used on).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

_SQRT_EPS = math.sqrt(2.2e-16)
_GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))


@dataclass(frozen=True)
class ScalarMinimum:
    """The result of :func:`minimize_bounded` (scipy's names): the best ``x``, ``fun`` there, ``nfev`` calls,
    ``status`` 0 solved, 1 out of calls, 2 NaN."""

    x: float
    fun: float
    nfev: int
    status: int

    @property
    def success(self) -> bool:
        return self.status == 0


def _sign1(v: float) -> float:
    """np.sign(v) + (v == 0): 1 for v ≥ 0, −1 below, NaN for NaN."""
    if v != v:
        return v
    return 1.0 if v >= 0 else -1.0


def _maximum(a: float, b: float) -> float:
    """np.maximum of two floats (a NaN wins)."""
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


def minimize_bounded(func: Callable[[float], float], bounds: tuple[float, float], xatol: float = 1e-5,
                     maxiter: int = 500) -> ScalarMinimum:
    """``scipy.optimize.minimize_scalar(func, bounds=bounds, method="bounded", options={"xatol": xatol,
    "maxiter": maxiter})``: golden section with parabolic steps on [lo, hi] (finite, lo ≤ hi)."""
    x1, x2 = (float(v) for v in bounds)
    if not (math.isfinite(x1) and math.isfinite(x2)):
        raise ValueError("Optimization bounds must be finite scalars.")
    if x1 > x2:
        raise ValueError("The lower bound exceeds the upper bound.")
    flag = 0
    a, b = x1, x2
    fulc = a + _GOLDEN * (b - a)
    nfc, xf = fulc, fulc
    rat = e = 0.0
    x = xf
    fx = func(x)
    num = 1
    fu = math.inf
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = _SQRT_EPS * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = 1
        if abs(e) > tol1:  # a parabolic fit?
            golden = 0
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r = e
            e = rat
            if (abs(p) < abs(0.5 * q * r)) and (p > q * (a - xf)) and (p < q * (b - xf)):  # acceptable
                rat = (p + 0.0) / q
                x = xf + rat
                if ((x - a) < tol2) or ((b - x) < tol2):
                    si = _sign1(xm - xf)
                    rat = tol1 * si
            else:
                golden = 1
        if golden:  # a golden-section step
            e = a - xf if xf >= xm else b - xf
            rat = _GOLDEN * e
        si = _sign1(rat)
        x = xf + si * _maximum(abs(rat), tol1)
        fu = func(x)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if (fu <= fnfc) or (nfc == xf):
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif (fu <= ffulc) or (fulc == xf) or (fulc == nfc):
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = _SQRT_EPS * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= maxiter:
            flag = 1
            break
    if math.isnan(xf) or math.isnan(fx) or math.isnan(fu):
        flag = 2
    return ScalarMinimum(xf, fx, num, flag)


def brentq(f: Callable[..., float], a: float, b: float, args: tuple = (), xtol: float = 2e-12,
           rtol: float = 8.881784197001252e-16, maxiter: int = 100) -> float:
    """``scipy.optimize.brentq(f, a, b, args, xtol, rtol, maxiter)``: a root of f in [a, b], f(a) and f(b) of
    opposite signs. ValueError for a bracket without a sign change or f returning NaN (as scipy's), RuntimeError
    when it does not converge in ``maxiter`` iterations."""
    if xtol <= 0:
        raise ValueError(f"xtol too small ({xtol:g} <= 0)")
    if rtol < 8.881784197001252e-16:
        raise ValueError(f"rtol too small ({rtol:g} < {8.881784197001252e-16:g})")

    def call(x: float) -> float:
        value = float(f(x, *args))
        if value != value:
            raise ValueError(f"The function value at x={x} is NaN; solver cannot continue.")
        return value

    xpre, xcur = float(a), float(b)
    xblk = fblk = spre = scur = 0.0
    fpre, fcur = call(xpre), call(xcur)
    if fpre * fcur > 0:
        raise ValueError("f(a) and f(b) must have different signs")
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    for _ in range(maxiter):
        if fpre != 0 and fcur != 0 and (math.copysign(1.0, fpre) != math.copysign(1.0, fcur)):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            limit = 3 * abs(sbis) - delta
            if 2 * abs(stry) < (abs(spre) if abs(spre) < limit else limit):  # a good short step (C's MIN)
                spre, scur = scur, stry
            else:  # bisect
                spre = scur = sbis
        else:  # bisect
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else (delta if sbis > 0 else -delta)
        fcur = call(xcur)
    raise RuntimeError(f"brentq failed to converge after {maxiter} iterations")

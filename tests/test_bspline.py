"""Uniform cubic B-splines (eq 12)."""

import numpy as np

from cell.model import bspline


def test_derivatives_match_finite_differences():
    rng = np.random.default_rng(0)
    ctrl = rng.normal(size=13)
    dt = 0.04
    t = np.linspace(0.001, 10 * dt - 0.001, 57)
    h = 1e-6
    th, w, a = bspline.evaluate(ctrl, dt, t)
    thp, wp, _ = bspline.evaluate(ctrl, dt, t + h)
    thm, wm, _ = bspline.evaluate(ctrl, dt, t - h)
    np.testing.assert_allclose(w, (thp - thm) / (2 * h), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(a, (wp - wm) / (2 * h), rtol=1e-5, atol=1e-4)


def test_knot_values_are_the_classic_formulas():
    rng = np.random.default_rng(1)
    c = rng.normal(size=13)
    dt = 0.05
    th, w, a = bspline.evaluate(c, dt, np.arange(11) * dt)
    i = np.arange(11)
    np.testing.assert_allclose(th, (c[i] + 4 * c[i + 1] + c[i + 2]) / 6, atol=1e-12)
    np.testing.assert_allclose(w, (c[i + 2] - c[i]) / (2 * dt), atol=1e-10)
    np.testing.assert_allclose(a, (c[i] - 2 * c[i + 1] + c[i + 2]) / dt**2, atol=1e-8)


def test_second_derivative_is_continuous_across_knots():
    rng = np.random.default_rng(2)
    c = rng.normal(size=13)
    dt = 0.05
    eps = 1e-9
    knots = np.arange(1, 10) * dt
    _, _, a_left = bspline.evaluate(c, dt, knots - eps)
    _, _, a_right = bspline.evaluate(c, dt, knots + eps)
    np.testing.assert_allclose(a_left, a_right, atol=1e-4)


def test_fit_reproduces_a_spline():
    rng = np.random.default_rng(4)
    c = rng.normal(size=13)
    t = np.linspace(0, 0.5, 200)
    th, _, _ = bspline.evaluate(c, 0.05, t)
    np.testing.assert_allclose(bspline.fit(t, th, 10, 0.05), c, atol=1e-9)

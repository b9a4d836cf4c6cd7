"""The phase-plane program's conic cases, stated with cvxpy: a row whose slack grows with √b, or the time bound.

The program of :mod:`.phase_plane` with the cone w ≤ √β (the lower bound of √b, where a row's slack grows
with it) or the motion time bounded through w (an SOCP), written once per program shape with cvxpy
parameters (DPP: every term is parameter × variables-only, the tangent slope folded into a parameter
matrix) and cached; a solve only sets the numbers. The LPs — nearly every solve — go to Clarabel directly
(:mod:`.phase_plane_lp`); this module, and cvxpy, is imported only when a conic program is needed.
"""

from __future__ import annotations

import warnings
from functools import lru_cache

import cvxpy as cp
import numpy as np

from ..model.forms import W


class _SegmentVars:
    def __init__(self, shape, G_m, need_w: bool):
        K, R = shape.cells, len(shape.groups)
        self.beta = cp.Variable(K + 1, nonneg=True)  # b / θ̇_t²: numbers near one for Clarabel
        self.w = cp.Variable(K + 1, nonneg=True) if need_w else None  # w ≤ √β
        self.p = {
            "Ca": cp.Parameter(R),  # row coefficient of θ̈, times θ̇_t² / (2Δθ)
            "Cb": cp.Parameter(R),  # row coefficient of θ̇², times θ̇_t²
            "SW": cp.Parameter((K + 1, R), nonpos=True),  # tangent slope ⊗ row coefficient of √b
            "const": cp.Parameter((K + 1, R)),  # the rest, tangent offsets included
            "beta_end": cp.Parameter(nonneg=True),
        }
        if shape.lower_w:
            self.p["Cwp"] = cp.Parameter(R, nonneg=True)
        G = np.zeros((R, 6))
        G[np.arange(R), shape.groups] = 1.0
        floor = np.ones((K, 1)) @ cp.reshape(G @ G_m, (1, R), order="C")
        dbeta = cp.reshape(self.beta[1:] - self.beta[:-1], (K, 1), order="C")
        ones_R = np.ones((1, R))
        p = self.p

        def ends(lo: slice):
            nodes = np.arange(K + 1)[lo]
            b_col = cp.reshape(self.beta[lo], (K, 1), order="C")
            expr = (
                dbeta @ cp.reshape(p["Ca"], (1, R), order="C")
                + b_col @ cp.reshape(p["Cb"], (1, R), order="C")
                + cp.multiply(p["SW"][nodes, :], b_col @ ones_R)
                + p["const"][nodes, :]
            )
            if shape.lower_w:
                expr = expr + cp.reshape(self.w[lo], (K, 1), order="C") @ cp.reshape(p["Cwp"], (1, R), order="C")
            return expr

        self.constraints = [
            self.beta[0] == 0,
            self.beta[K] == p["beta_end"],
            ends(slice(0, K)) >= floor,
            ends(slice(1, K + 1)) >= floor,
        ]
        if self.w is not None:
            self.constraints.append(cp.square(self.w) <= self.beta)


class Compiled:
    """A DPP program for given segment shapes; parameters are set per solve."""

    def __init__(self, shapes: tuple, fixed_groups: tuple[int, ...], time_bound: bool, tie_break: float, cap: float):
        self.m = cp.Variable(6)
        self.s = cp.Variable()
        F = np.zeros((len(fixed_groups), 6))
        F[np.arange(len(fixed_groups)), fixed_groups] = 1.0
        self.fixed = cp.Parameter(len(fixed_groups))  # slacks no motion changes (rest at θ_0, joint limits)
        need_w = time_bound
        self.segments = [_SegmentVars(shape, self.m, need_w or shape.lower_w) for shape in shapes]
        cons = [self.m >= self.s, self.m <= cap, self.fixed >= F @ self.m]
        for seg in self.segments:
            cons += seg.constraints
        if time_bound:
            self.time_scale = [cp.Parameter(nonneg=True) for _ in shapes]  # 2|Δθ| / (θ̇_t T_max)
            cons.append(
                sum(scale * cp.sum(cp.inv_pos(seg.w[:-1] + seg.w[1:])) for scale, seg in zip(self.time_scale, self.segments))
                <= 1.0
            )
        self.problem = cp.Problem(cp.Maximize(self.s + tie_break * cp.sum(self.m)), cons)
        assert self.problem.is_dcp(dpp=True)


def reset() -> None:
    """Forget the compiled programs (see :func:`.phase_plane.reset_caches`)."""
    compiled.cache_clear()


@lru_cache(maxsize=32)
def compiled(shapes, fixed_groups, time_bound, tie_break, cap) -> Compiled:
    """The program of these segment shapes (:class:`.phase_plane._Shape`), built once."""
    return Compiled(shapes, fixed_groups, time_bound, tie_break, cap)


def _set(d, v: _SegmentVars, bK: float, b_bar: np.ndarray) -> None:
    """Set a segment's parameters (``d``: its :class:`.phase_plane._SegmentData`) for tangent points b̄."""
    p = v.p
    _, p["Ca"].value, p["Cb"].value, p["beta_end"].value, p["const"].value, p["SW"].value = d.numbers(bK, b_bar)
    if "Cwp" in p:
        p["Cwp"].value = np.maximum(d.C[:, W], 0.0) * np.sqrt(bK)


def solve_cvxpy(prog: Compiled, data, bK: float, b_bar):
    """One round through the cached cvxpy program: (status, value, s, margins, β per segment)."""
    for d, v, bb in zip(data, prog.segments, b_bar):
        _set(d, v, bK, bb)
    try:
        with warnings.catch_warnings():  # "optimal_inaccurate" is reported in the status
            warnings.simplefilter("ignore", UserWarning)
            prog.problem.solve(solver=cp.CLARABEL)
        status = prog.problem.status
    except cp.error.SolverError:
        return "solver_error", -np.inf, -np.inf, None, ()
    if status not in ("optimal", "optimal_inaccurate"):
        return status, -np.inf, -np.inf, None, ()
    return (status, float(prog.problem.value), float(prog.s.value), np.asarray(prog.m.value, float).copy(),
            tuple(v.beta.value for v in prog.segments))

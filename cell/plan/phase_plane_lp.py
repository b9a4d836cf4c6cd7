"""The phase-plane program as a linear program handed to Clarabel directly, without cvxpy.

When no row's slack grows with √b and the motion time is not bounded — every
program of the paper's cell but the rare too-slow one — the phase-plane
program of :mod:`.phase_plane` is an LP. cvxpy states it clearly (and still
does, for the conic cases), but re-applying its parameters costs more than
Clarabel's solve (``get_problem_data`` ≈ 3.4 ms of a 9 ms solve on the
sorting demo's compile). Here the same LP is written as Clarabel's
``min qᵀx s.t. Ax + s = b, s ∈ K`` from the numbers of
:class:`.phase_plane._SegmentData`: the sparsity pattern of A is built once
per program shape (cached), a solve only fills its values.

Variables x = [m (6 normalised margins), s (their smallest), β of each
segment (K+1 each, β = b/θ̇_t²)]; maximise s + ε Σ m subject to

    β_0 = 0, β_K = β_end                                   (zero cone)
    m_i ≥ s, m_i ≤ MARGIN_CAP, m_g(j) ≤ fixed_j            (nonnegative cone)
    every moving row at both ends of every cell ≥ m_g(row)
    β ≥ 0

— the rows of ``_SegmentVars.constraints``, term for term.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import clarabel
import numpy as np

@dataclass(frozen=True)
class CscMatrix:
    """A matrix in compressed sparse column form, as Clarabel's Python binding reads one: it takes any object with
    ``data``, ``indices`` (row of each entry), ``indptr`` (each column's first entry), ``nnz``, ``shape`` and
    ``has_canonical_format`` (rows sorted within each column, no entry twice: :func:`csc_order` makes them so).
    Used instead of scipy.sparse, whose import (~0.25 s) would be most of a fresh ``cell plan``'s start-up."""

    data: np.ndarray
    indices: np.ndarray
    indptr: np.ndarray
    shape: tuple[int, int]

    has_canonical_format = True

    @property
    def nnz(self) -> int:
        return len(self.data)

    @classmethod
    def zeros(cls, m: int, n: int) -> CscMatrix:
        return cls(np.zeros(0), np.zeros(0, np.int64), np.zeros(n + 1, np.int64), (m, n))


def csc_order(rows, cols, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The CSC layout of the entries at (rows, cols), each position at most once: (order, indices, indptr), with
    CSC entry e the input entry ``order[e]`` — by column, rows ascending within each (scipy's sorted indices)."""
    rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
    order = np.lexsort((rows, cols))
    if len(order) > 1 and np.any((np.diff(cols[order]) == 0) & (np.diff(rows[order]) == 0)):
        raise ValueError("an entry of the pattern given twice")
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=shape[1]))]).astype(np.int64)
    return order, rows[order], indptr


# Clarabel's statuses as cvxpy names them (cvxpy's clarabel_conif.STATUS_MAP), so callers see one vocabulary
STATUS = {
    "Solved": "optimal", "AlmostSolved": "optimal_inaccurate",
    "PrimalInfeasible": "infeasible", "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "DualInfeasible": "unbounded", "AlmostDualInfeasible": "unbounded_inaccurate",
    "MaxIterations": "user_limit", "MaxTime": "user_limit",
}


@dataclass(frozen=True)
class LPResult:
    status: str  # as cvxpy's
    value: float  # s + ε Σ m
    s: float
    margins: np.ndarray  # (6,)
    betas: tuple[np.ndarray, ...]  # (K+1,) per segment


class _Pattern:
    """The sparsity of A for one program shape: which entry of the value vector lands where in CSC order."""

    def __init__(self, shapes: tuple[tuple[int, tuple[int, ...]], ...], fixed_groups: tuple[int, ...]):
        rows, cols = [], []
        self.n_var = 7 + sum(k + 1 for k, _ in shapes)
        self.offsets = []  # index of β_0 of each segment
        o = 7
        for k, _ in shapes:
            self.offsets.append(o)
            o += k + 1
        r = 0
        # zero cone: β_0 = 0, β_K = β_end
        for (k, _), o in zip(shapes, self.offsets):
            rows += [r, r + 1]
            cols += [o, o + k]
            r += 2
        self.n_zero = r
        # m_i − s ≥ 0: A = [−1 on m_i, +1 on s]; m_i ≤ CAP: A = +1 on m_i
        for i in range(6):
            rows += [r, r]
            cols += [i, 6]
            r += 1
        for i in range(6):
            rows.append(r)
            cols.append(i)
            r += 1
        for g in fixed_groups:  # m_g ≤ fixed
            rows.append(r)
            cols.append(g)
            r += 1
        self.seg_rows = []
        for (k, groups), o in zip(shapes, self.offsets):
            R = len(groups)
            g = np.asarray(groups, int)
            first = r
            # left end of cell j, row q: entries β_j, β_{j+1}, m_g; then the right ends likewise
            j = np.repeat(np.arange(k), R)
            q = np.tile(np.arange(R), k)
            for side in range(2):
                rr = first + side * k * R + j * R + q
                rows += list(np.repeat(rr, 3))
                cols += list(np.stack([o + j, o + j + 1, g[q]], axis=1).ravel())
            r = first + 2 * k * R
            self.seg_rows.append((first, k, R))
            rows += list(range(r, r + k + 1))  # β ≥ 0: A = −1
            cols += list(range(o, o + k + 1))
            r += k + 1
        self.n_con = r
        self.perm, self.indices, self.indptr = csc_order(rows, cols, (r, self.n_var))  # CSC entry e holds value[perm[e]]
        self.cones = [clarabel.ZeroConeT(self.n_zero), clarabel.NonnegativeConeT(r - self.n_zero)]
        self.P = CscMatrix.zeros(self.n_var, self.n_var)
        self._templates(shapes, fixed_groups)
        self.solver, self.tie_break = None, None  # Clarabel's setup of this shape, reused (data updates)


    def _templates(self, shapes, fixed_groups) -> None:
        """The values of A and b in the order the rows were laid out above, every number a solve does not change
        filled in; where each segment's own numbers go (``values`` offsets, ``b`` offsets, the β_end slot)."""
        n_seg, n_fixed = len(shapes), len(fixed_groups)
        values = [np.ones(2 * n_seg), np.tile([-1.0, 1.0], 6), np.ones(6), np.ones(n_fixed)]
        b = [np.zeros(2 * n_seg), np.zeros(6), np.zeros(6), np.zeros(n_fixed)]
        v, w = sum(len(a) for a in values), 2 * n_seg + 12
        self.b_fixed = slice(w, w + n_fixed)
        self.b_end = [2 * i + 1 for i in range(n_seg)]
        self.v_seg, self.b_seg = [], []
        w += n_fixed
        for k, groups in shapes:
            R = len(groups)
            block = np.zeros((k, R, 3))
            block[..., 2] = 1.0  # the margin's coefficient
            values += [block.ravel(), block.ravel(), -np.ones(k + 1)]
            b += [np.zeros(2 * k * R + k + 1)]
            self.v_seg.append(v)
            self.b_seg.append(w)
            v += 2 * k * R * 3 + k + 1
            w += 2 * k * R + k + 1
        self.values0, self.b0 = np.concatenate(values), np.concatenate(b)
        self.b_cap = slice(2 * n_seg + 6, 2 * n_seg + 12)


@lru_cache(maxsize=32)
def _pattern(shapes, fixed_groups) -> _Pattern:
    return _Pattern(shapes, fixed_groups)


def reset() -> None:
    """Forget every shape's solver (see :func:`.phase_plane.reset_caches`)."""
    _pattern.cache_clear()


def _settings() -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()  # Clarabel's defaults, as cvxpy passes them, but for presolve:
    s.verbose = False
    s.presolve_enable = False  # it only drops rows with infinite bounds (none here) and would forbid data updates
    return s


def solve_lp(segments, fixed_values: np.ndarray, fixed_groups: tuple[int, ...], tie_break: float, cap: float) -> LPResult:
    """Solve the LP for the given segment numbers.

    Parameters
    ----------
    segments : sequence of (groups (R,) int, Ca (R,), Cb (R,), beta_end, const (K+1, R), SW (K+1, R)) — the
        numbers ``_SegmentData.numbers`` gives (row coefficient of θ̈ × θ̇_t²/(2Δθ), of θ̇² × θ̇_t², β at the end,
        constant slacks with tangent offsets, tangent slopes × θ̇_t²).
    fixed_values, fixed_groups : slacks no motion changes, and their groups.
    """
    shapes = tuple((int(sw.shape[0] - 1), tuple(int(g) for g in groups)) for groups, _, _, _, _, sw in segments)
    pat = _pattern(shapes, tuple(fixed_groups))
    values, b = pat.values0.copy(), pat.b0.copy()
    b[pat.b_cap] = cap
    b[pat.b_fixed] = fixed_values
    for i, (groups, ca, cb, beta_end, const, sw) in enumerate(segments):
        k, R = sw.shape[0] - 1, len(groups)
        b[pat.b_end[i]] = beta_end
        v, n = pat.v_seg[i], k * R * 3
        # left end: Ca(β_{j+1} − β_j) + (Cb + SW_j) β_j + const_j − m ≥ 0  →  A = [Ca − Cb − SW_j, −Ca, +1]
        left = values[v:v + n].reshape(k, R, 3)
        left[..., 0] = (ca - cb) - sw[:-1]
        left[..., 1] = -ca
        # right end: Ca(β_{j+1} − β_j) + (Cb + SW_{j+1}) β_{j+1} + const_{j+1} − m ≥ 0  →  A = [Ca, −Ca − Cb − SW_{j+1}, +1]
        right = values[v + n:v + 2 * n].reshape(k, R, 3)
        right[..., 0] = ca
        right[..., 1] = (-ca - cb) - sw[1:]
        w = pat.b_seg[i]
        b[w:w + k * R] = const[:-1].ravel()
        b[w + k * R:w + 2 * k * R] = const[1:].ravel()
    data = values[pat.perm]
    if pat.solver is None:  # the first solve of this shape sets Clarabel up; later ones only swap the numbers
        A = CscMatrix(data, pat.indices, pat.indptr, (pat.n_con, pat.n_var))
        q = np.zeros(pat.n_var)
        q[:6] = -tie_break
        q[6] = -1.0
        pat.solver, pat.tie_break = clarabel.DefaultSolver(pat.P, q, A, b, pat.cones, _settings()), tie_break
    else:
        assert pat.tie_break == tie_break  # (part of the cache key)
        pat.solver.update(A=data, b=b)
    sol = pat.solver.solve()
    status = STATUS.get(str(sol.status), "solver_error")
    if status not in ("optimal", "optimal_inaccurate"):
        return LPResult(status, -np.inf, -np.inf, np.full(6, -np.inf), ())
    x = np.asarray(sol.x, float)
    betas = tuple(x[o : o + k + 1] for (k, _), o in zip(shapes, pat.offsets))
    return LPResult(status, -float(sol.obj_val), float(x[6]), x[:6].copy(), betas)

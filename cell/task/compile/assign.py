"""Which arriving part goes to which free nest: an optimal assignment, not first come, first served.

Each (part, nest) pair has a score — the planner's smallest normalised
margin for the throw the ẏ rule picks, in the static cell — or −inf when no
clear, feasible throw exists. :func:`assign` maximises, in this order, the
number of parts that get a nest, the smallest score among them (the
weakest throw of the job), and the sum of scores; the last two by the
Hungarian method (:func:`scipy.optimize.linear_sum_assignment`), the
bottleneck by bisection over the scores. Ties go to the assignment that
keeps arrival order and nest order together (part i to nest i).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

TIE = 1e-9  # weight of the order-keeping tie-break, far below any difference of margins that matters


def _matching(allowed: np.ndarray) -> int:
    if not allowed.any():
        return 0
    rows, cols = linear_sum_assignment(-allowed.astype(float))
    return int(allowed[rows, cols].sum())


def assign(scores) -> tuple[int | None, ...]:
    """For each part (row of ``scores`` (n_parts, n_nests)), its nest (column), or None.

    Parameters
    ----------
    scores : (n, m) float — higher is better, −inf where the pair is impossible.
    """
    scores = np.asarray(scores, float)
    n, m = scores.shape
    feasible = np.isfinite(scores)
    best = _matching(feasible)
    if best == 0:
        return (None,) * n
    levels = np.unique(scores[feasible])[::-1]  # descending
    lo, hi = 0, len(levels) - 1  # find the largest threshold that still matches `best` parts
    while lo < hi:
        mid = (lo + hi) // 2
        if _matching(scores >= levels[mid]) >= best:
            hi = mid
        else:
            lo = mid + 1
    allowed = feasible & (scores >= levels[lo])
    i, j = np.indices(scores.shape)
    cost = np.where(allowed, -scores + TIE * (i - j) ** 2, 1e9)
    rows, cols = linear_sum_assignment(cost)
    out: list[int | None] = [None] * n
    for r, c in zip(rows, cols):
        if allowed[r, c]:
            out[r] = int(c)
    return tuple(out)

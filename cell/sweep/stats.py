"""A sweep's statistics: the success rate with an exact confidence interval, and which parameters go with failure."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
from scipy import stats


def success_interval(successes: int, samples: int, level: float = 0.95) -> tuple[float, float]:
    """Clopper–Pearson interval of a success rate (exact: never narrower than its level claims, also at 0 or n)."""
    if samples == 0:
        return (0.0, 1.0)
    ci = stats.binomtest(successes, samples).proportion_ci(confidence_level=level, method="exact")
    return (float(ci.low), float(ci.high))


@dataclass(frozen=True)
class Association:
    """How one parameter differs between failed and successful samples.

    ``auc``: the probability that a failed sample's value exceeds a successful
    one's (Mann–Whitney U / (n_f n_s)); 0.5 is no association, 1 failures at
    high values only, 0 at low values only. ``p``: the two-sided U test.
    """

    name: str
    auc: float
    p: float

    @property
    def side(self) -> str:
        return "high" if self.auc > 0.5 else "low"

    def to_dict(self) -> dict:
        return {"parameter": self.name, "auc": self.auc, "p_value": self.p, "failures_at": self.side}


def associations(results: list[dict]) -> list[Association]:
    """Every varied parameter, most associated with failure first (by p); empty without both outcomes."""
    failed = [r for r in results if not r["success"]]
    passed = [r for r in results if r["success"]]
    if not failed or not passed:
        return []
    out = []
    for name in results[0]["params"]:
        f = np.array([r["params"][name] for r in failed])
        s = np.array([r["params"][name] for r in passed])
        if np.ptp(np.concatenate([f, s])) == 0:
            continue  # pinned
        u, p = stats.mannwhitneyu(f, s, alternative="two-sided")
        out.append(Association(name, float(u / (len(f) * len(s))), float(p)))
    return sorted(out, key=lambda a: (a.p, -abs(a.auc - 0.5)))


def failure_counts(results: list[dict]) -> dict[str, int]:
    return dict(Counter(r["failure"] or "unknown" for r in results if not r["success"]).most_common())

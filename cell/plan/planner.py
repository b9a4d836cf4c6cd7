"""One entry point over every planner, for the learner, the task layer and the CLI."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..model import ThrowModel
from .convex import ConvexOptions, plan_convex
from .result import PlanResult
from .sqp import SQPOptions, plan_sqp

METHODS = ("convex", "sqp")
DEFAULT_METHOD = "convex"  # tools/bench_plan.py: the optimum of 64 SQP starts, ~50× faster


class Planner(Protocol):
    """Anything that plans a throw of ``model``'s part to goal z = (x, y, φ, ẏ) [m, m, rad, m/s]."""

    def __call__(self, model: ThrowModel, goal: np.ndarray) -> PlanResult: ...


def plan(model: ThrowModel, goal, method: str = DEFAULT_METHOD, seed: int = 0) -> PlanResult:
    """Plan with the named method and its default options (``seed``: the SQP's random starts)."""
    goal = np.asarray(goal, float)
    if method == "convex":
        return plan_convex(model, goal, ConvexOptions())
    if method == "sqp":
        return plan_sqp(model, goal, SQPOptions(seed=seed))
    raise ValueError(f"unknown planning method {method!r} (expected one of {', '.join(METHODS)})")

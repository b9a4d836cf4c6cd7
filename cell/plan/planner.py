"""One entry point over every planner, for the learner, the task layer and the CLI."""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol

import numpy as np

from ..model import ThrowModel
from .convex import ConvexOptions, plan_convex, timed_out, timed_out_result
from .result import PlanFailure, PlanResult, PlanStatus
from .sqp import SQPOptions, plan_sqp

METHODS = ("convex", "sqp")
DEFAULT_METHOD = "convex"  # tools/bench_plan.py: the optimum of 64 SQP starts, ~50× faster
ERROR_REASON = "the planner raised"  # how the reason of a plan whose planner raised begins (its failure: RAISED)

__all__ = ["DEFAULT_METHOD", "METHODS", "Planner", "error_result", "plan", "raised", "timed_out", "timed_out_result"]


class Planner(Protocol):
    """Anything that plans a throw of ``model``'s part to goal z = (x, y, φ, ẏ) [m, m, rad, m/s]."""

    def __call__(self, model: ThrowModel, goal: np.ndarray) -> PlanResult: ...


def plan(model: ThrowModel, goal, method: str = DEFAULT_METHOD, seed: int = 0, time_limit_s: float | None = None) -> PlanResult:
    """Plan with the named method and its default options (``seed``: the SQP's random starts).

    ``time_limit_s``: the convex planner's wall-clock budget (None: none; the SQP has none). A planner
    that raises gives a ``solver_failed`` plan whose reason names the exception (:func:`raised`):
    planning returns results, so a job compiles with that goal infeasible and a run goes on.
    """
    goal = np.asarray(goal, float)
    if method not in METHODS:
        raise ValueError(f"unknown planning method {method!r} (expected one of {', '.join(METHODS)})")
    try:
        if method == "convex":
            return plan_convex(model, goal, replace(ConvexOptions(), time_limit_s=time_limit_s))
        return plan_sqp(model, goal, SQPOptions(seed=seed))
    except Exception as err:  # noqa: BLE001 (any failure of a solver is the plan's reason, not the caller's crash)
        return error_result(goal, err, method)


def error_result(goal, err: BaseException, method: str = "unknown") -> PlanResult:
    """The plan of a goal whose planner raised ``err``."""
    return PlanResult(PlanStatus.SOLVER_FAILED, method, "none", float("nan"), np.asarray(goal, float),
                      reason=f"{ERROR_REASON} {type(err).__name__}: {err}", failure=PlanFailure.RAISED)


def raised(result: PlanResult) -> bool:
    """Whether ``result`` stands for a planner that raised."""
    return result.failure is PlanFailure.RAISED

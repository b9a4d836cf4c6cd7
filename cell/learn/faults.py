"""Injected planner faults: a planner wrapper that fails on chosen calls, for testing that a run survives them.

A fault names the call it hits (the planner's n-th call while learning one
goal, counted from 1; in a job run call 1 is the first trial, which repeats
the compiled plan) and what happens: ``raise`` makes the planner raise
:class:`InjectedPlannerError`, ``timeout`` makes it return what the convex
planner returns when its wall-clock budget runs out. Everything else passes
through to the real planner, so the run around the fault is the real one.
Faults are data (``cell.run.RunOptions.planner_faults``), not patches of
module globals.
"""

from __future__ import annotations

from dataclasses import dataclass

from cell.plan import Planner, PlanResult
from cell.plan.planner import timed_out_result

FAULT_KINDS = ("raise", "timeout")
INJECTED_TIME_LIMIT_S = 0.0  # the budget an injected timeout reports


class InjectedPlannerError(RuntimeError):
    """The exception an injected ``raise`` fault throws."""


@dataclass(frozen=True)
class PlannerFault:
    """Fail the planner's ``call``-th call (from 1) while learning goal ``goal`` (its order; None: every goal)."""

    call: int
    kind: str = "raise"
    goal: int | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"unknown planner fault {self.kind!r} (expected one of {', '.join(FAULT_KINDS)})")
        if self.call < 1:
            raise ValueError("a planner fault's call counts from 1")

    def for_goal(self, order: int) -> bool:
        return self.goal is None or self.goal == order


class FaultyPlanner:
    """``planner`` with ``faults`` injected on their calls; ``calls`` counts the calls made so far."""

    def __init__(self, planner: Planner, faults=()):
        self.planner = planner
        self.faults = {f.call: f for f in faults}
        self.calls = 0

    def __call__(self, model, goal) -> PlanResult:
        self.calls += 1
        fault = self.faults.get(self.calls)
        if fault is None:
            return self.planner(model, goal)
        if fault.kind == "raise":
            raise InjectedPlannerError(f"injected planner failure on call {self.calls}")
        return timed_out_result(goal, INJECTED_TIME_LIMIT_S)


def with_faults(planner: Planner, faults, goal: int | None = None) -> Planner:
    """``planner`` with the ``faults`` that apply to goal ``goal`` (all of them when None); itself when none do."""
    chosen = [f for f in faults if goal is None or f.for_goal(goal)]
    return FaultyPlanner(planner, chosen) if chosen else planner

"""Fakes with known answers, shared by the tests: a planner that plans nothing, a thrower with an exact response."""

from __future__ import annotations

import numpy as np
from conftest import PAPER_GOAL

from cell.learn import Observation
from cell.plan import PlanFailure, PlanResult, PlanStatus

BIAS = np.array([0.006, -0.004, np.radians(1.2), 0.03])  # 7 mm, 1.2°, 0.03 m/s


def fake_plan(model, z, feasible=True) -> PlanResult:
    """A "plan" of z: feasible, or out of reach; no trajectory (the fake throwers need only its goal)."""
    if feasible:
        return PlanResult(PlanStatus.OPTIMAL, "fake", "none", 0.0, np.asarray(z, float))
    return PlanResult(PlanStatus.INFEASIBLE, "fake", "none", 0.0, np.asarray(z, float), reason="out of reach",
                      failure=PlanFailure.OUT_OF_REACH)


class AffinePlant:
    """z = z_d + slope (ẑ − z_d) + bias (+ noise(trial)): a thrower whose response to the virtual goal is known exactly.

    ``truth_offset`` is added to the truth it reports beside the measurement (which must never steer learning);
    ``grasp`` is the grasp state every throw reports.
    """

    def __init__(self, goal=PAPER_GOAL, bias=BIAS, slope=1.0, noise=None, truth_offset=0.0, grasp="held"):
        self.goal, self.bias = np.asarray(goal, float), np.asarray(bias, float)
        self.slope = np.broadcast_to(np.asarray(slope, float), (4,))
        self.noise, self.truth_offset, self.grasp = noise, truth_offset, grasp

    def __call__(self, plan, trial):
        z = self.goal + self.slope * (plan.goal - self.goal) + self.bias
        measured = z + (0 if self.noise is None else self.noise(trial))
        return Observation(True, measured, np.full(4, 1e-6), z + self.truth_offset, self.grasp)

"""A seeded suite of reachable goals, for tests and benchmarks of learning."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.model import ThrowModel
from cell.plan import Planner, plan


@dataclass(frozen=True)
class GoalBox:
    """Where suite goals are drawn (uniformly): x, y [m], φ [deg], ẏ [m/s]."""

    x: tuple[float, float] = (-0.15, 0.15)
    y: tuple[float, float] = (0.25, 0.50)
    phi_deg: tuple[float, float] = (90.0, 210.0)
    ydot: tuple[float, float] = (-1.0, 0.5)


def reachable_goals(
    model: ThrowModel, count: int, seed: int = 0, box: GoalBox = GoalBox(), planner: Planner | None = None, max_draws: int = 1000
) -> list[np.ndarray]:
    """``count`` goals z = (x, y, φ [rad], ẏ) drawn from ``box`` that the planner reaches with the nominal model.

    A draw is kept when some flight-inverse release lies in the arm's box and
    the planner returns a feasible plan for it. Raises RuntimeError if fewer
    than ``count`` are found in ``max_draws`` draws.
    """
    planner = planner or (lambda m, z: plan(m, z))
    rng = np.random.default_rng(seed)
    goals: list[np.ndarray] = []
    for _ in range(max_draws):
        z = np.array([rng.uniform(*box.x), rng.uniform(*box.y), np.radians(rng.uniform(*box.phi_deg)), rng.uniform(*box.ydot)])
        if any(r.feasible for r in model.releases(z)) and planner(model, z).feasible:
            goals.append(z)
            if len(goals) == count:
                return goals
    raise RuntimeError(f"only {len(goals)} reachable goals in {max_draws} draws")

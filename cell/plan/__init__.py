"""Motion planning: from a goal and the nominal model to an arm trajectory.

No pybullet, no mcap: planning imports only the model and solvers. Every name is loaded on first use
(``from cell.plan import plan_convex``): a command imports the planners it runs, and cvxpy only a conic
program needs (:mod:`.phase_plane_conic`).
"""

from __future__ import annotations

import importlib

_HOMES = {
    "ConvexOptions": ".convex", "plan_convex": ".convex",
    "NLPOptions": ".nlp", "OBJECTIVES": ".nlp", "ThrowNLP": ".nlp",
    "PhasePlaneOptions": ".phase_plane", "reset_caches": ".phase_plane",
    "YdotWindows": ".windows", "ydot_windows": ".windows",
    "ConstraintReport": ".result", "PlanFailure": ".result", "PlanResult": ".result", "PlanStatus": ".result",
    "Release": ".result", "Samples": ".result", "SolverStats": ".result", "StartRecord": ".result",
    "Trajectory": ".result",
    "DEFAULT_METHOD": ".planner", "METHODS": ".planner", "Planner": ".planner", "plan": ".planner",
    "SQPOptions": ".sqp", "plan_sqp": ".sqp",
    "Verification": ".verify", "verify": ".verify",
}


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(_HOMES[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ConvexOptions",
    "plan_convex",
    "PhasePlaneOptions",
    "reset_caches",
    "YdotWindows",
    "ydot_windows",
    "NLPOptions",
    "OBJECTIVES",
    "ThrowNLP",
    "ConstraintReport",
    "PlanFailure",
    "PlanResult",
    "PlanStatus",
    "Release",
    "Samples",
    "SolverStats",
    "StartRecord",
    "Trajectory",
    "DEFAULT_METHOD",
    "METHODS",
    "Planner",
    "plan",
    "SQPOptions",
    "plan_sqp",
    "Verification",
    "verify",
]

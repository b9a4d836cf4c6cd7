"""Motion planning: from a goal and the nominal model to an arm trajectory.

No pybullet, no mcap: planning imports only the model and solvers.
"""

from .convex import ConvexOptions, plan_convex
from .nlp import NLPOptions, OBJECTIVES, ThrowNLP
from .phase_plane import PhasePlaneOptions, reset_caches
from .windows import YdotWindows, ydot_windows
from .result import ConstraintReport, PlanFailure, PlanResult, PlanStatus, Release, Samples, SolverStats, StartRecord, Trajectory
from .planner import DEFAULT_METHOD, METHODS, Planner, plan
from .sqp import SQPOptions, plan_sqp
from .verify import Verification, verify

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

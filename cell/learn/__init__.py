"""Learning control: the virtual-goal loop (eqs 26–27) over any planner and any thrower.

``virtual_goal`` is the algorithm, over the ``Planner`` and ``Thrower``
protocols: it imports neither the simulator nor a planner of its own choosing
(the thrower on the PyBullet plant is :mod:`cell.run.sim_thrower`).
``issues`` names what can go wrong in a trial; ``faults`` injects planner
failures for tests; ``suite`` draws seeded suites of reachable goals.
"""

from .issues import Issue
from .virtual_goal import (GoalError, LearningRun, LearnOptions, Observation, StopReason, TargetTolerance, Thrower, Trial,
                           error_dict, learn, state_dict)

__all__ = ["GoalError", "Issue", "LearningRun", "LearnOptions", "Observation", "StopReason", "Thrower", "TargetTolerance", "Trial",
           "error_dict", "learn", "state_dict"]

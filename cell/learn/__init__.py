"""Learning control: the virtual-goal loop (eqs 26–27) over any planner and any thrower.

``virtual_goal`` is the algorithm (no simulator); ``sim_thrower`` connects it
to the PyBullet plant and is imported on first use. ``issues`` names what can
go wrong in a trial; ``faults`` injects planner failures for tests.
"""

from .issues import Issue
from .virtual_goal import GoalError, LearningRun, LearnOptions, Observation, Thrower, Tolerance, Trial, learn

__all__ = ["GoalError", "Issue", "LearningRun", "LearnOptions", "Observation", "Thrower", "Tolerance", "Trial", "learn"]

"""What can go wrong in a learning trial, by name, so that a run can report it and a test can find it.

The thrower reports what it saw (the camera, the grasp); the learner adds
what it met and did (the planner, an unreachable virtual goal, divergence).
Details are one line each and hold only simulated quantities and settings,
never wall-clock times, so that two runs of one seed report the same.
"""

from __future__ import annotations

from dataclasses import dataclass

PLANNER_ERROR = "planner_error"  # the planner raised: the trial is a failed plan with the exception as its reason
PLANNER_TIMEOUT = "planner_timeout"  # the planner ran out of its wall-clock budget
PLAN_FAILED = "plan_failed"  # the planner returned no feasible plan (the goal or virtual goal out of reach)
VIRTUAL_GOAL_UNREACHABLE = "virtual_goal_unreachable"  # the step of eq (27) was halved until the planner reached it
NO_MEASUREMENT = "no_measurement"  # the camera's fit failed (too few frames)
FRAMES_DROPPED = "frames_dropped"  # more frames lost than the camera usually loses
CAMERA_OUTLIERS = "camera_outliers"  # markers the robust fit rejected as gross errors
FLIGHT_DISTURBED = "flight_disturbed"  # frames in a row that do not fit a free flight (the part touched something)
GRASP_LOST = "grasp_lost"  # the part slipped, rolled or lifted on the arm before the commanded release
DIVERGED = "diverged"  # the measured error grew trial after trial: learning stopped
MISLOADED = "misloaded"  # a part from the conveyor settled out of pose on the arm: not thrown, another was loaded

KINDS = (PLANNER_ERROR, PLANNER_TIMEOUT, PLAN_FAILED, VIRTUAL_GOAL_UNREACHABLE, NO_MEASUREMENT, FRAMES_DROPPED,
         CAMERA_OUTLIERS, FLIGHT_DISTURBED, GRASP_LOST, DIVERGED, MISLOADED)


@dataclass(frozen=True)
class Issue:
    """One thing that went wrong in a trial: its ``kind`` (one of :data:`KINDS`) and what was seen."""

    kind: str
    detail: str

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown issue kind {self.kind!r}")

    def to_dict(self) -> dict:
        return {"kind": self.kind, "detail": self.detail}

    def __str__(self) -> str:
        return f"{self.kind}: {self.detail}"

"""Running a whole job on the simulated cell (``cell run``), logged to one MCAP file.

``runner.run_job`` is the entry point: load, compile, then per goal learn on
the plant in the cell as it is at that goal's turn, throw for real, judge the
landing (``orchestrate``, ``verdict``); ``emit`` writes everything to the log
on one simulated clock, ``render`` draws the camera's images, ``scene3d``
lifts the planar cell into the 3-D world of the plant and of Foxglove.
"""

from .orchestrate import RunOptions
from .result import PartOutcome, RunResult, Timing, format_table
from .runner import DEFAULT_JOB, run_job

__all__ = ["DEFAULT_JOB", "PartOutcome", "RunOptions", "RunResult", "Timing", "format_table", "run_job"]

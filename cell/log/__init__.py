"""The run's log: one MCAP file, Foxglove protobuf schemas where one fits, JSON with JSON Schema for the rest.

``writer.McapLog`` writes (safe on error and interrupt), ``foxglove`` builds
Foxglove messages from plain numbers, ``schemas`` holds the JSON Schemas,
``read`` reads a log back. Nothing outside this package knows the MCAP format.
"""

from .writer import LogExistsError, LogWriteError, McapLog, interrupts_between_records

__all__ = ["LogExistsError", "LogWriteError", "McapLog", "interrupts_between_records"]

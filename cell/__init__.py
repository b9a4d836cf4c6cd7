"""cell: throwing manipulation in automated workcells with a one-joint arm."""

__version__ = "0.1.0"

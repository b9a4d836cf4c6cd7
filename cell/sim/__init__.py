"""The plant: a PyBullet world of the arm and the part, one trial at a time, and the flight camera.

``spec`` (the plant's SI description) imports without pybullet, so the task
layer can build it from files; everything else is loaded on first use.
Never imports ``cell.plan`` or ``cell.learn``: the learner and the ``cell
throw`` command connect planner and plant.
"""

from __future__ import annotations

import importlib

from .spec import (
    ArmBody,
    CameraSpec,
    Contact,
    JointFriction,
    PartBody,
    PartError,
    PlantSpec,
    ReleaseSpec,
    SimSettings,
    Stoppers,
    Tracking,
)

_LAZY = {
    "Plant": "plant",
    "ThrowCommand": "throw",
    "run_trial": "throw",
    "TrialRecord": "record",
    "GraspReport": "record",
    "SeparationReport": "record",
    "GRASP_STATES": "record",
    "World": "world",
    "Frames": "camera",
    "BallisticFit": "camera",
    "observe": "camera",
    "fit_ballistic": "camera",
    "markers_uv": "part",
}

__all__ = [
    "ArmBody",
    "CameraSpec",
    "Contact",
    "JointFriction",
    "PartBody",
    "PartError",
    "PlantSpec",
    "ReleaseSpec",
    "SimSettings",
    "Stoppers",
    "Tracking",
    *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

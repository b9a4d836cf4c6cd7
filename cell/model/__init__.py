"""Nominal physics of throwing with a one-joint arm (paper Section III).

Imports only numpy, scipy and trimesh: no planner, simulator or logger. Every name is loaded on first use
(``from cell.model import ThrowModel``), so that reading a part file does not import the flight inverse's solvers.
"""

from __future__ import annotations

import importlib

_HOMES = {
    "ArmModel": ".arm", "TorqueSpeedCurve": ".arm",
    "GROUPS": ".constraints", "ConstraintSet": ".constraints", "throw_constraints": ".constraints",
    "FlightBox": ".flight", "FlightRoot": ".flight", "flight_inverse": ".flight", "flight_map": ".flight",
    "flight_jacobian": ".flight", "flight_states": ".flight", "wrap_angle": ".flight",
    "ThrowModel": ".nominal",
    "RestingGeometry": ".part", "resting_geometry": ".part",
}


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(_HOMES[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ArmModel",
    "TorqueSpeedCurve",
    "GROUPS",
    "ConstraintSet",
    "throw_constraints",
    "FlightBox",
    "FlightRoot",
    "flight_map",
    "flight_inverse",
    "flight_jacobian",
    "flight_states",
    "wrap_angle",
    "ThrowModel",
    "RestingGeometry",
    "resting_geometry",
]

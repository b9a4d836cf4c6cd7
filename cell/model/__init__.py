"""Nominal physics of throwing with a one-joint arm (paper Section III).

Imports only numpy, scipy and trimesh: no planner, simulator or logger.
"""

from .arm import ArmModel, TorqueSpeedCurve
from .constraints import GROUPS, ConstraintSet, throw_constraints
from .flight import FlightBox, FlightRoot, flight_inverse, flight_map, flight_jacobian, flight_states, wrap_angle
from .nominal import ThrowModel
from .part import RestingGeometry, resting_geometry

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

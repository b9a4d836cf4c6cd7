"""The nominal throwing model: what the planners believe about part and arm."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arm import ArmModel, torque_form
from .flight import FlightBox, flight_inverse
from .forms import features
from .grasp import grasp_forms
from .part import RestingGeometry


@dataclass(frozen=True)
class ThrowModel:
    """Part resting geometry + arm + gravity [m/s²], SI throughout."""

    part: RestingGeometry
    arm: ArmModel
    gravity: float = 9.81
    flight_time_max: float = 2.0

    @property
    def d(self) -> float:
        """CoM height above the arm's top surface [m] (thin plate + part)."""
        return self.arm.plate_thickness + self.part.height

    @property
    def box(self) -> FlightBox:
        a = self.arm
        return FlightBox(a.theta_min, a.theta_max, a.theta_dot_max, a.radius_min, a.radius_max, self.flight_time_max)

    def grasp_forms(self, radius: float) -> np.ndarray:
        """(3, 7) linear forms of N, M_A, M_B (see :mod:`cell.model.forms`)."""
        return grasp_forms(self.part, radius, self.d, self.gravity)

    def torque_form(self, radius: float) -> np.ndarray:
        """(7,) linear form of the joint torque, eq (20)."""
        return torque_form(self.arm, self.part.mass, self.part.inertia, radius, self.d, self.gravity)

    def quantities(self, radius: float, theta, theta_dot, theta_ddot) -> dict[str, np.ndarray]:
        """N [N], M_A, M_B [N m] and τ [N m] at n instants, each (n,)."""
        f = features(theta, theta_dot, theta_ddot)
        g = f @ self.grasp_forms(radius).T
        return {"N": g[:, 0], "M_A": g[:, 1], "M_B": g[:, 2], "tau": f @ self.torque_form(radius)}

    def releases(self, goal):
        """All flight-inverse roots for goal z = (x, y, φ, ẏ); see :func:`flight_inverse`."""
        return flight_inverse(goal, self.d, self.gravity, self.box)

    def feasible_releases(self, goal):
        """The roots of :meth:`releases` inside the arm's box, the same and in the same order, found faster."""
        return flight_inverse(goal, self.d, self.gravity, self.box, feasible_only=True)

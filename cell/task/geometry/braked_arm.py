"""The arm after the release, as a body a flight must clear.

At the release instant the arm brakes at ``brake_fraction`` of its torque
limit until it stops, then holds there (:mod:`cell.sim.throw`). A flight
that rises and comes back down past the pivot can land on it: the plant
counts that as a collision, so the compiler must too.

While it brakes the arm trails the part: the part keeps the speed it left
with while the plate decelerates behind it (it stops in ~30 ms from 9 rad/s
in the paper's cell), so it cannot catch the part. From the moment it stops
it is a static body — the main plate and, around the throwing radius, the
thin plate and the stoppers on it — where it stopped, which
:meth:`BrakedArm.stop` finds by integrating the nominal arm (inertia,
torque–speed curve, viscous friction, gravity of the arm alone) from the
planned release, braking at the layout's ``plant.release.brake_fraction``
(the one value of the plant section the compiler reads: it is what the
controller is told to do, not a mismatch of the world). The plant's arm stops a little short of that: it lags the
plan at the release and its joint friction is larger (the paper's throw:
0.462 rad against the nominal 0.482, 15 % of the 0.136 rad it brakes
through). So the body covers every angle of the last ``SHORT`` of the
braking: each of its pieces is the convex hull of the piece at both ends of
that range (the arc between bulges out of the hull by at most
r (1 − cos(δ/2)), 35 µm at the plate's end, inside any margin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cell.model import ThrowModel

from ..files.units import MM
from .clearance import Body
from .planar import Pose2, convex_hull, rectangle

SHORT = 0.3  # the plant's arm may stop this fraction of the nominal braking angle short of the nominal stop
STEP_S = 5e-4  # integration step of the braking [s] (the plant's)
NAME = "braked arm"  # what messages call it (``arm`` names the arm's own limits)
END_GAP = 0.01  # the thin plate and stoppers reach this far beyond the part's ends [m] (plant: 3 mm stopper + 5 mm plate)


@dataclass(frozen=True)
class BrakedArm:
    """The layout's arm geometry in its own frame (u along the plate from the pivot, v up from its top surface)."""

    model: ThrowModel
    plate: tuple[float, float, float, float]  # (u0, u1, v0, v1) of the main plate [m]
    raised: float  # thin plate plus stoppers above the top surface [m]
    brake_fraction: float
    required: float  # the clearance a flight keeps from it [m]: the job's margin

    @classmethod
    def of(cls, layout, model: ThrowModel, margin: float) -> BrakedArm:
        a = layout.data.arm
        L, t, off = a.plate.length_mm * MM, a.plate.thickness_mm * MM, a.pivot_offset_mm * MM
        return cls(model, (-off - L / 2, -off + L / 2, -t, 0.0), (a.thrower_plate.thickness_mm + a.stoppers.height_mm) * MM,
                   float(layout.data.plant.release.brake_fraction), float(margin))

    def stop(self, theta: float, theta_dot: float) -> tuple[float, float]:
        """(time after release [s], angle [rad]) at which the arm braking from (θ_t, θ̇_t) comes to rest."""
        arm, g = self.model.arm, self.model.gravity
        # plain floats in the loop (it runs for every ẏ probe): ξ(|θ̇|) = min_k (a_k + b_k |θ̇|)
        lines = [(float(a), float(b)) for a, b in zip(*arm.torque_curve.pieces())]
        brake, b_visc, J = self.brake_fraction, arm.viscous_friction, arm.inertia
        gu, gv = g * arm.first_moment_u, g * arm.first_moment_v

        def accel(th, w):
            limit = min(a + b * abs(w) for a, b in lines)
            tau = -brake * math.copysign(limit, w) - b_visc * w - (gu * math.cos(th) - gv * math.sin(th))
            return tau / J

        th, w, t = float(theta), float(theta_dot), 0.0
        direction = math.copysign(1.0, w) if w else 0.0
        while w * direction > 0.0 and t < 2.0:
            a = accel(th, w)
            w_next = w + a * STEP_S
            if w_next * direction <= 0.0:  # stops within this step
                dt = -w / a
                return t + dt, th + 0.5 * w * dt
            th += 0.5 * (w + w_next) * STEP_S
            w, t = w_next, t + STEP_S
        return t, th

    def body(self, u) -> Body:
        """The arm at rest after the release u = (θ_t, θ̇_t, r, t_f), from the moment it stops."""
        theta, theta_dot, radius = float(u[0]), float(u[1]), float(u[2])
        t_stop, theta_stop = self.stop(theta, theta_dot)
        part = self.model.part
        u0, u1, v0, v1 = self.plate
        local = [rectangle(u0, min(u1, 0.0), v0, v1), rectangle(max(u0, 0.0), u1, v0, v1),  # each side of the pivot
                 rectangle(radius - part.l_B - END_GAP, radius + part.l_A + END_GAP, 0.0, self.raised)]
        ends = (Pose2(0.0, 0.0, theta_stop - SHORT * (theta_stop - theta)), Pose2(0.0, 0.0, theta_stop))
        pieces = tuple(convex_hull(np.concatenate([X.apply(r) for X in ends])) for r in local if _area(r) > 0.0)
        return Body(NAME, pieces, self.required, after=t_stop)


def _area(rect: np.ndarray) -> float:
    return float(np.ptp(rect[:, 0]) * np.ptp(rect[:, 1]))


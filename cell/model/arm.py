"""The one-joint arm: inverse dynamics (eq 20) and actuator limits (eqs 7–10)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .forms import form


@dataclass(frozen=True)
class TorqueSpeedCurve:
    """ξ: the largest torque magnitude available at a joint speed magnitude.

    Piecewise linear through ``speeds`` [rad/s] (increasing, from 0 to the
    speed limit) and ``torques`` [N m]. It must be non-increasing and concave:
    then ξ(|θ̇|) = min_k min(a_k + b_k θ̇, a_k − b_k θ̇) over its pieces, so the
    torque limit is a set of constraints linear in (τ, θ̇) — smooth for the
    SQP and convex for the phase-plane planner.
    """

    speeds: tuple[float, ...]
    torques: tuple[float, ...]

    def __post_init__(self) -> None:
        w = np.asarray(self.speeds, float)
        t = np.asarray(self.torques, float)
        if w.ndim != 1 or w.shape != t.shape or w.size < 2:
            raise ValueError("torque–speed curve needs at least two (speed, torque) points")
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(t))):
            raise ValueError("torque–speed curve has a non-finite value")
        if w[0] != 0.0 or np.any(np.diff(w) <= 0):
            raise ValueError("torque–speed curve speeds must start at 0 and increase")
        if np.any(t <= 0) or np.any(np.diff(t) > 0):
            raise ValueError("torque–speed curve torques must be > 0 and non-increasing")
        slopes = np.diff(t) / np.diff(w)
        if np.any(np.diff(slopes) > 1e-12 * max(1.0, np.abs(slopes).max())):
            raise ValueError("torque–speed curve must be concave (slopes non-increasing)")

    @property
    def peak(self) -> float:
        """Torque at standstill [N m] — the τ_max of eq (10) and the τ margin's scale."""
        return float(self.torques[0])

    def pieces(self) -> tuple[np.ndarray, np.ndarray]:
        """Lines (a_k, b_k), torque = a_k + b_k |θ̇|, whose minimum is ξ."""
        w = np.asarray(self.speeds, float)
        t = np.asarray(self.torques, float)
        b = np.diff(t) / np.diff(w)
        a = t[:-1] - b * w[:-1]
        return a, b

    def __call__(self, speed) -> np.ndarray:
        a, b = self.pieces()
        s = np.abs(np.asarray(speed, float))[..., None]
        return np.min(a + b * s, axis=-1)


@dataclass(frozen=True)
class ArmModel:
    """Nominal arm parameters, SI.

    Attributes
    ----------
    inertia : kg m^2 — the arm about the pivot (plate and reflected rotor inertia; the
        thin plate and stoppers are light and lumped in, not modelled per radius).
    first_moment_u, first_moment_v : kg m — Σ m·u and Σ m·v of the arm's mass in
        the arm frame; gravity torque about the pivot is −g (S_u cos θ − S_v sin θ).
    theta_min, theta_max : rad — joint limits (7).
    theta_dot_max : rad/s — speed limit (8), symmetric.
    torque_curve : ξ of (10); its peak is τ_max.
    viscous_friction : N m s/rad — τ_friction = b θ̇.
    radius_min, radius_max : m — the range of the throwing radius.
    plate_thickness : m — the thin plate under the part: the part's resting
        face lies this far above the arm's top surface.
    stopper_height : m — height of the stoppers above the thin plate.
    plate_friction : friction between a part and the thin plate's lining (the carry's no-slip row; the
        throw relies on the stoppers, as the paper does).
    """

    inertia: float
    first_moment_u: float
    first_moment_v: float
    theta_min: float
    theta_max: float
    theta_dot_max: float
    torque_curve: TorqueSpeedCurve
    viscous_friction: float
    radius_min: float
    radius_max: float
    plate_thickness: float
    stopper_height: float
    plate_friction: float = 1.2

    def __post_init__(self) -> None:
        if not (self.inertia > 0):
            raise ValueError(f"arm inertia must be > 0 (got {self.inertia})")
        if not (-np.pi / 2 - 1e-12 <= self.theta_min < self.theta_max <= np.pi / 2 + 1e-12):
            raise ValueError("joint limits must satisfy -90° <= theta_min < theta_max <= 90°")
        if not (self.theta_dot_max > 0):
            raise ValueError("theta_dot_max must be > 0")
        if abs(self.torque_curve.speeds[-1] - self.theta_dot_max) > 1e-9 * self.theta_dot_max:
            raise ValueError("the torque–speed curve must end at theta_dot_max")
        if self.viscous_friction < 0:
            raise ValueError("viscous friction must be >= 0")
        if not (0 < self.radius_min <= self.radius_max):
            raise ValueError("throwing radius range must satisfy 0 < min <= max")
        if self.plate_thickness < 0 or self.stopper_height < 0:
            raise ValueError("plate thickness and stopper height must be >= 0")

    @property
    def torque_max(self) -> float:
        return self.torque_curve.peak


def torque_form(arm: ArmModel, part_mass: float, part_inertia: float, radius: float, d: float, gravity: float) -> np.ndarray:
    """(7,) linear form of the joint torque τ = J_R θ̈ + h(θ, θ̇)  (eq 20), N m.

    J_R is the arm's inertia plus the part's about the pivot (J + m(r² + d²));
    h holds viscous friction and the gravity torque of arm and part (the part
    is at arm coordinates (r, d)). Centrifugal and Coriolis terms vanish for a
    rigid body on a single revolute joint.
    """
    J_R = arm.inertia + part_inertia + part_mass * (radius**2 + d**2)
    S_u = arm.first_moment_u + part_mass * radius
    S_v = arm.first_moment_v + part_mass * d
    return form(
        theta_ddot=J_R,
        theta_dot=arm.viscous_friction,
        cos=gravity * S_u,
        sin=-gravity * S_v,
    )

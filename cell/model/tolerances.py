"""Numerical tolerances of the nominal model and planners, each with its reason."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    # Hull vertices within this height of the lowest one belong to the resting
    # face: meshes exported in mm and scaled carry ~1e-9 m rounding.
    resting_face_m: float = 1e-6
    # A flight-inverse root is accepted when g(u) reproduces the goal to this
    # (after Newton polishing it is ~1e-14; the CLI promises 1e-6).
    flight_residual: float = 1e-9
    # Two roots closer than this (in the scaled u box) are the same root.
    root_merge: float = 1e-7
    # A plan is feasible when every normalised margin on the dense grid is at
    # least this: zero would accept a plan that touches a limit.
    feasible_margin: float = 0.0
    # A constraint is "binding" when its normalised margin is within this of
    # the smallest one.
    binding: float = 1e-3


TOL = Tolerances()

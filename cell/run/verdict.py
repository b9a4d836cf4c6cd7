"""The verdict of a production throw: collisions in flight, and the landing against its tolerance.

In flight — from the moment the part leaves the arm to its first touch of
its target — any contact is a collision (the arm's links included): the
verdict names both bodies and the time. The landing is judged on the pose
the part comes to rest in (``physics``) or is held in (``ideal``), against
the goal — for a part mated with an earlier part, against its place on that
part as that part really lies, so an assembly is judged as assembled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.sim.landing import ARM_NAMES, ProductionRecord

from .result import PartFailure
from .scene3d import WorldPose

REST_WINDOW_S = 0.05  # the part must have been this still for this long at the end
RELEASE_SLACK_S = 1e-3  # an arm contact that starts this soon after separation is still the release


@dataclass(frozen=True)
class LandingTolerance:
    """When a part at rest counts as placed (the layout's ``landing:`` section, in SI)."""

    position: float  # m
    angle: float  # rad, in the throwing plane
    tilt: float  # rad, out of it
    rest_speed: float  # m/s

    def miss(self, distance: float, angle: float, tilt: float) -> str | None:
        """Why a pose this far from where it belongs does not count (None: it does)."""
        if distance > self.position or angle > self.angle or tilt > self.tilt:
            return (f"{distance * 1e3:.1f} mm, {np.degrees(angle):.2f}° and tilted {np.degrees(tilt):.2f}° from its place "
                    f"(tolerance {self.position * 1e3:.1f} mm, {np.degrees(self.angle):.2f}°, tilt {np.degrees(self.tilt):.1f}°)")
        return None


@dataclass(frozen=True, eq=False)
class Landing:
    """What the production throw came to."""

    ok: bool
    reason: str | None
    collision: str | None
    pose: WorldPose | None  # where the part rests (or is held)
    expected: WorldPose | None
    position_error: float  # m
    angle_error: float  # rad, in the plane
    tilt: float  # rad, out of the plane
    rest_speed: float  # m/s over the last REST_WINDOW_S
    landed_at: float  # s after release of the first touch of the target (NaN: none)
    contacts: tuple[dict, ...]
    failure: PartFailure | None = None  # why it is not placed (None: it is)


def classify_contacts(prod: ProductionRecord, targets) -> tuple[list[dict], float]:
    """Every contact after release as a dict (kind: release, collision, target, after_landing) and the landing time."""
    release = prod.trial.release_time
    start = prod.flight_start
    first = prod.first_contact(targets, after=start)
    landed = first.start if first is not None else np.inf
    out = []
    for c in prod.contacts:
        if c.body in ARM_NAMES and c.start <= start + RELEASE_SLACK_S:
            kind = "release"  # the part leaving the arm, not a collision
        elif c.body in targets:
            kind = "target"
        elif c.start < landed:
            kind = "collision"
        else:
            kind = "after_landing"
        out.append({"body": c.body, "kind": kind, "start_after_release": c.start - release,
                    "end_after_release": c.end - release, "peak_force": c.peak_force})
    return out, (landed - release if np.isfinite(landed) else float("nan"))


def judge(prod: ProductionRecord, part_name: str, targets, expected: WorldPose, R_AP, tol: LandingTolerance) -> Landing:
    """The landing of ``part_name``: collisions, where it came to rest, and its errors against ``expected``."""
    rec = prod.trial
    contacts, landed_at = classify_contacts(prod, targets)
    hits = [c for c in contacts if c["kind"] == "collision"]
    collision = None
    if hits:
        c = hits[0]
        collision = f"{part_name} hit {c['body']} at {c['start_after_release']:.3f} s after release"
    pose = WorldPose(np.asarray(rec.position_W[-1], float), np.asarray(rec.R_WP[-1], float))
    n = max(int(round(REST_WINDOW_S / rec.time_step)), 1)
    speed = float(np.max(np.linalg.norm(rec.state[-n:, 3:5], axis=1)))
    distance, angle, tilt = expected.error_to(pose, R_AP)
    failure, reason = None, None
    if collision:
        failure, reason = PartFailure.COLLISION, f"collision in flight: {collision}"
    elif not np.isfinite(landed_at):
        failure, reason = PartFailure.NEVER_LANDED, "never touched its target"
    elif speed > tol.rest_speed:
        failure, reason = PartFailure.NOT_AT_REST, f"not at rest ({speed * 1e3:.0f} mm/s at the end of the landing)"
    elif tol.miss(distance, angle, tilt):
        failure, reason = PartFailure.OFF_TARGET, f"came to rest {tol.miss(distance, angle, tilt)}"
    return Landing(reason is None, reason, collision, pose, expected, distance, angle, tilt, speed, landed_at,
                   tuple(contacts), failure)

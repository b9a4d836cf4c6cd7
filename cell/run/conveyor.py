"""The conveyor of a run: when parts reach the belt's end, the queue there, and where each waiting part lies.

Parts reach the belt's end at the conveyor's rate — one every 60 / rate_per_min
seconds from the start of production — or at the feed's own ``arrive_s``.
A part waits there until the arm is back at the load pose with the part
before it at rest; the parts behind it wait in line on the belt. A queue
longer than the conveyor's ``buffer`` means the conveyor outruns the arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cell.model import frames
from cell.sim.loading import BeltEnd, belt_pose
from cell.task.files.units import MM

from .scene3d import WorldPose

QUEUE_GAP_M = 0.005  # between parts waiting in line on the belt


@dataclass(frozen=True)
class ConveyorSpec:
    """The layout's conveyor in SI: rate [parts/min], load angle [rad], the belt's end, the buffer [parts]."""

    rate_per_min: float
    load_angle: float
    belt: BeltEnd
    buffer: int

    @property
    def period_s(self) -> float:
        return 60.0 / self.rate_per_min

    @classmethod
    def of(cls, layout) -> ConveyorSpec | None:
        cv = layout.data.conveyor
        if cv is None:
            return None
        belt = BeltEnd(cv.end.x_mm * MM, cv.end.y_mm * MM, math.radians(cv.end.angle_deg))
        return cls(float(cv.rate_per_min), math.radians(cv.load_angle_deg), belt, int(cv.buffer))


def feed_sets_arrivals(job) -> bool:
    """The feed gives its parts' ``arrive_s`` (else they come at the conveyor's rate)."""
    seq = job.data.feed.sequence if job.data.feed is not None else None
    return bool(seq) and seq[0].arrive_s is not None


def arrival_times(job, conveyor: ConveyorSpec, count: int) -> list[float]:
    """When each of the first ``count`` parts of the feed reaches the belt's end [s after production starts]."""
    if feed_sets_arrivals(job):
        return [float(it.arrive_s) for it in job.data.feed.sequence[:count]]
    return [k * conveyor.period_s for k in range(count)]


def waiting_pose(conveyor: ConveyorSpec, resting, R_AP, place: int) -> WorldPose:
    """Where the part ``place`` in line (0: at the belt's end) lies on the belt, in the world."""
    c0, angle = belt_pose(conveyor.belt, resting)
    along = place * (resting.l_A + resting.l_B + QUEUE_GAP_M)
    c = c0 + along * np.array([math.cos(angle), math.sin(angle)])
    return WorldPose(frames.plane_to_world(c), frames.part_rotation(angle, R_AP))


@dataclass
class Queue:
    """The parts at the belt's end: who arrived when, who was taken when; the longest line seen."""

    arrivals: dict[int, float] = field(default_factory=dict)  # order → arrival [s, run clock]
    taken: dict[int, float] = field(default_factory=dict)  # order → when the carrier took it

    def waiting(self, t: float) -> list[int]:
        """Orders waiting at ``t`` [s], first in line first."""
        out = [o for o, a in self.arrivals.items() if a <= t and not (o in self.taken and self.taken[o] <= t)]
        return sorted(out, key=lambda o: (self.arrivals[o], o))

    def length(self, t: float) -> int:
        return len(self.waiting(t))

    def longest(self, until: float = math.inf) -> tuple[int, float]:
        """(the longest line, when first reached) up to ``until`` — the line is longest just after an arrival."""
        best, when = 0, math.nan
        for o, a in sorted(self.arrivals.items(), key=lambda kv: kv[1]):
            if a > until:
                break
            n = self.length(a)
            if n > best:
                best, when = n, a
        return best, when

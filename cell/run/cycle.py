"""A throw as a cycle of the production cell, where plan and plant meet: load, carry, throw, brake, return.

For a plan (the throw from rest at θ_0 to the release), :class:`CycleRunner`
plans what the cell does around it with :mod:`cell.plan.rest_to_rest` — the
carry from the conveyor's load pose to θ_0 with the part on the plate, and,
once the plant's arm has stopped after the braking, the return of the empty
arm to the load pose — and runs it on the plant: the loading from the belt's
end (:mod:`cell.sim.loading`), then the cycle (:class:`cell.sim.throw.Cycle`).

The return waits until the part has left the arm's reach: the planned
flight's CoM farther from the pivot than the arm's far end (the thin plate
reaches beyond the main plate's end at large radii) plus the part's own
radius and ``REACH_MARGIN_M``, for good (the compiler certified the flight
against the arm braked and held, not against the arm moving back; returning
as soon as the arm stopped, the arm caught the blocks thrown right of it).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from cell.model.flight import flight_states
from cell.plan.rest_to_rest import RestToRest, plan_carry, plan_return
from cell.sim.loading import LoadRecord, load_part
from cell.sim.world import PLATE_MARGIN
from cell.sim.throw import Cycle, JointMotion, RestStop, ThrowCommand, run_trial

from .conveyor import ConveyorSpec

REACH_MARGIN_M = 0.02
MISLOAD_RETRIES = 3  # a teach trial takes another part this many times when one is misloaded


class MotionFailed(RuntimeError):
    """A carry or return that cannot be planned (the reason names the constraint)."""


def joint_motion(motion: RestToRest) -> JointMotion:
    if not motion.feasible:
        raise MotionFailed(motion.reason)
    return JointMotion(motion.duration, motion.evaluate, motion.feedforward)


def part_radius(body) -> float:
    """The part's largest distance from its CoM [m]."""
    return float(np.max(np.linalg.norm(np.asarray(body.vertices, float) - np.asarray(body.com, float), axis=1)))


def clear_after(plan, model, reach: float) -> float:
    """How long after the release [s] the planned flight's CoM stays farther than ``reach`` [m] from the pivot."""
    rel = plan.release
    t = np.linspace(0.0, rel.flight_time, 400)
    xy = flight_states([rel.theta, rel.theta_dot, rel.radius, rel.flight_time], model.d, model.gravity, t)[:, :2]
    inside = np.flatnonzero(np.hypot(xy[:, 0], xy[:, 1]) <= reach)
    return float(t[min(inside[-1] + 1, t.size - 1)]) if inside.size else 0.0


@dataclass(frozen=True, eq=False)
class CycleTimes:
    """One cycle on its own clock [s from the loading's start]: the plant's phase boundaries."""

    load: float  # the loading's end (the part settled on the plate)
    carry: float  # the carry's end (at rest at θ_0)
    dwell: float  # the throw's start
    release: float
    stopped: float  # the arm at rest after the braking
    return_start: float
    return_end: float
    end: float  # the cycle's end: back at the load pose, the part at rest (or the record's end)

    @classmethod
    def of(cls, load: LoadRecord, record) -> CycleTimes:
        ph = {name: (a, b) for name, a, b in record.phases}
        t0 = load.duration
        ret = ph.get("return", (record.t[-1], record.t[-1]))
        return cls(t0, t0 + ph["carry"][1], t0 + ph["dwell"][1], t0 + record.release_time, t0 + ph["brake"][1],
                   t0 + ret[0], t0 + ret[1], t0 + float(record.t[-1] + record.time_step))

    def phases(self) -> dict[str, float]:
        """Durations [s]: load, carry (with the rest at θ_0), throw, brake, return (with its wait for the part to
        clear the arm), settle (back at the load pose until the part rests)."""
        return {"load": self.load, "carry": self.dwell - self.load, "throw": self.release - self.dwell,
                "brake": self.stopped - self.release, "return": self.return_end - self.stopped,
                "settle": max(self.end - self.return_end, 0.0)}


class CycleRunner:
    """Runs plans as cycles on ``plant`` (a :class:`~cell.sim.plant.Plant`, its world a cell's) for one part and model."""

    def __init__(self, plant, model, body, conveyor: ConveyorSpec, seed: int = 0, theta: float | None = None):
        """``theta``: where the arm is now (None: at the load pose); every episode starts where the last left it."""
        self.plant, self.model, self.body, self.conveyor = plant, model, body, conveyor
        self.seed = int(seed)
        self.theta = conveyor.load_angle if theta is None else float(theta)
        self._carry = lru_cache(maxsize=16)(self._plan_carry)

    def reach(self, radius: float) -> float:
        """How far from the pivot [m] the part must be before the arm may move back: the arm's far end (the
        main plate, or the thin plate and its outer stopper beyond it), the part's own radius, a margin."""
        spec, res = self.plant.spec, self.body.resting
        plate = spec.arm.plate_length / 2 + abs(spec.arm.pivot_offset)
        thin = radius + res.l_A + spec.stoppers.outer_clearance + spec.stoppers.thickness + PLATE_MARGIN
        return max(plate, thin) + part_radius(self.body) + REACH_MARGIN_M

    def _plan_carry(self, radius: float, theta0: float) -> JointMotion:
        return joint_motion(plan_carry(self.model, radius, self.conveyor.load_angle, theta0))

    def plan_return(self, theta_stopped: float) -> JointMotion:
        return joint_motion(plan_return(self.model.arm, self.model.gravity, theta_stopped, self.conveyor.load_angle))

    def load(self, radius: float, stream: tuple[int, ...]) -> LoadRecord:
        """A part from the belt's end onto the arm waiting with its plate at ``radius`` [m]; ``stream``
        seeds the carrier's placement error."""
        rng = np.random.default_rng([self.seed, *stream])
        load = load_part(self.plant.world, self.conveyor.belt, self.conveyor.load_angle, radius,
                         self.model.torque_form(radius), rng, theta_start=self.theta)
        self.theta = float(load.theta[-1])
        return load

    def cycle(self, plan, command: ThrowCommand, load: LoadRecord, rest: RestStop | None = None) -> Cycle:
        """The cycle around ``command`` (``plan``'s) with the part where ``load`` left it."""
        theta0 = float(np.ravel(plan.trajectory.evaluate(0.0)[0])[0])
        return Cycle(self.conveyor.load_angle, self._carry(float(command.radius), theta0), self.plan_return,
                     return_delay=clear_after(plan, self.model, self.reach(float(command.radius))),
                     part_offset=tuple(map(float, load.offset)), rest=rest, arm_start=float(load.theta[-1]))

    def run(self, plan, command: ThrowCommand, load: LoadRecord):
        """The cycle of ``command`` on the plant (a learning trial's): its record."""
        return self.ran(run_trial(self.plant.world, command, cycle=self.cycle(plan, command, load)))

    def ran(self, record):
        """Note where a cycle's record left the arm (the next episode starts there); the record."""
        self.theta = float(record.theta[-1])
        return record


"""The production throw: the trial's throw in the real cell, watched for contacts, and its landing.

:func:`run_production` runs :func:`~cell.sim.throw.run_trial` in a
:class:`~cell.sim.cell_world.CellWorld` for the flight and ``settle`` more
seconds, and books every contact of the thrown part with anything (the arm's
links, pallets, fixtures, obstacles, parts placed before) per body as
intervals on the plant clock. Two landing models:

- ``physics``: PyBullet's contacts carry the part to wherever it comes to rest;
- ``ideal`` (the paper's assumption): on its first contact with a target body
  the part is held where it is (made static), so the rest of the record
  shows it there.

The verdict (did it rest in its nest, within tolerance) is the caller's:
this module reports what happened, in the world frame and the plant's clock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cell_world import CellWorld
from .record import TrialRecord
from .throw import ThrowCommand, run_trial
from .world import LINK_NAMES

ARM_NAMES = frozenset(LINK_NAMES.values())
CAPTURE_MODELS = ("ideal", "physics")


@dataclass(frozen=True)
class ContactSpan:
    """Contact of the thrown part with one body: first and last step [s, plant clock], peak normal force [N]."""

    body: str
    start: float
    end: float
    peak_force: float


@dataclass(frozen=True, eq=False)
class ProductionRecord:
    """What the production throw did.

    Attributes
    ----------
    trial : the ground truth, step by step (flight and landing included).
    contacts : every contact interval of the part from the release on (one per body and touch), in order.
    capture : ``ideal`` or ``physics``.
    captured_at : s on the plant clock when the ideal capture held the part (NaN: not held, or physics).
    placed_after : name → (CoM (3,) m, R_WP (3, 3)) of every part placed before, at the end.
    """

    trial: TrialRecord
    contacts: tuple[ContactSpan, ...]
    capture: str
    captured_at: float
    placed_after: dict

    @property
    def flight_start(self) -> float:
        """When the part left the arm [s, plant clock] (the commanded release if it never separated cleanly)."""
        sep = self.trial.separation.time_after_release
        return self.trial.release_time + (sep if np.isfinite(sep) else 0.0)

    def first_contact(self, bodies, after: float) -> ContactSpan | None:
        """The earliest contact with one of ``bodies`` starting at or after ``after`` [s]."""
        spans = [c for c in self.contacts if c.body in bodies and c.end >= after]
        return min(spans, key=lambda c: c.start, default=None)


def run_production(world: CellWorld, command: ThrowCommand, targets, capture: str, cycle=None) -> ProductionRecord:
    """Throw ``command`` in the cell; ``targets``: names of the bodies the part is meant to land on.

    ``command.record_after_release`` sets how long the landing is simulated (at most: a ``cycle`` with a
    :class:`~cell.sim.throw.RestStop` ends once the part rests); ``cycle`` (a :class:`~cell.sim.throw.Cycle`):
    the throw as a cycle of the production cell.
    """
    if capture not in CAPTURE_MODELS:
        raise ValueError(f"capture must be one of {CAPTURE_MODELS} (got {capture!r})")
    targets = frozenset(targets)
    dt = world.spec.sim.time_step
    spans: dict[str, list[list[float]]] = {}  # name → intervals [start, end, peak force]
    state = {"held": None}
    cid = world.client.id

    import pybullet

    def on_step(k: int) -> None:
        t = k * dt
        part = world.part_id
        for cp in pybullet.getContactPoints(bodyA=part, physicsClientId=cid):
            name = world.name_of(cp[2], cp[4])
            intervals = spans.setdefault(name, [])
            if intervals and t - intervals[-1][1] <= 1.5 * dt:  # the same contact, still going
                intervals[-1][1] = t
                intervals[-1][2] = max(intervals[-1][2], cp[9])
            else:
                intervals.append([t, t, cp[9]])
            if capture == "ideal" and state["held"] is None and name in targets:
                state["held"] = t
                pybullet.resetBaseVelocity(part, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
                pybullet.changeDynamics(part, -1, mass=0.0, physicsClientId=cid)

    record = run_trial(world, command, on_step=on_step, cycle=cycle)
    release = record.release_time
    contacts = tuple(sorted(
        (ContactSpan(n, a, b, float(f)) for n, intervals in spans.items() for a, b, f in intervals
         if not (n in ARM_NAMES and b < release)),  # resting on the arm before the release is no event
        key=lambda c: (c.start, c.body),
    ))
    placed_after = {name: world.placed_pose(name) for name in world.placed_ids}
    held = state["held"]
    return ProductionRecord(record, contacts, capture, float("nan") if held is None else held, placed_after)

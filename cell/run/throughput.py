"""How fast the cell works: each part's cycle by phase, and the job's parts per minute, utilisation and queue.

Times are on the run's clock [s]. A part's cycle runs from the moment the
carrier takes it at the belt's end (``start``) to the moment the cell may
take the next: the arm back at the load pose and the part at rest (``end``).
Its phases (:data:`PHASES`): ``wait`` at the belt's end before the carrier
takes it, ``load`` (onto the waiting arm, settled), ``carry`` (to the
throw's start angle, with the rest there), ``throw`` (the motion to the
release), ``brake``, ``return`` (back to the load pose, with its wait for
the part to clear the arm's reach), ``settle`` (the arm at the load pose
until the part rests). Production's rate: the parts cycled over the span
from the first arrival to the last cycle's end; the sustainable rate: one
part per mean cycle (what the arm keeps up with when it never waits); the
utilisation: the cycles' share of the span.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cell.json_numbers import finite_or_none

PHASES = ("wait", "load", "carry", "throw", "brake", "return", "settle")


@dataclass(frozen=True)
class PartCycle:
    """One part's cycle: when it arrived, when the carrier took it, when the cell was free again; its phases [s]."""

    order: int
    part: str
    arrival: float
    start: float
    end: float
    phases: dict
    misloaded: bool = False

    @property
    def cycle(self) -> float:
        """From the carrier taking it to the cell free again [s]."""
        return self.end - self.start

    def to_dict(self) -> dict:
        out = {"order": self.order, "part": self.part, "arrival_s": self.arrival, "start_s": self.start,
               "end_s": self.end, "cycle_s": self.cycle, "misloaded": self.misloaded}
        out.update({f"{k}_s": float(self.phases.get(k, 0.0)) for k in PHASES})
        return out


@dataclass(frozen=True)
class Throughput:
    """The production phase's numbers (see the module); ``overflow``: why the run stopped early (None: it did not)."""

    parts: tuple[PartCycle, ...]
    conveyor_rate_per_min: float
    buffer: int
    teach_s: float
    start: float
    end: float
    longest_queue: int
    longest_queue_at: float
    placed: int
    overflow: str | None = None
    arrival_rate_per_min: float | None = None  # the feed's own arrive_s: the rate they came at (None: the conveyor's)

    @property
    def span(self) -> float:
        return self.end - self.start

    @property
    def parts_per_min(self) -> float:
        return 60.0 * len(self.parts) / self.span if self.span > 0 else math.nan

    @property
    def placed_per_min(self) -> float:
        return 60.0 * self.placed / self.span if self.span > 0 else math.nan

    @property
    def mean_cycle(self) -> float:
        return sum(p.cycle for p in self.parts) / len(self.parts) if self.parts else math.nan

    @property
    def sustainable_per_min(self) -> float:
        return 60.0 / self.mean_cycle if self.parts and self.mean_cycle > 0 else math.nan

    @property
    def utilisation(self) -> float:
        return sum(p.cycle for p in self.parts) / self.span if self.span > 0 else math.nan

    def to_dict(self) -> dict:
        """The ``throughput`` object of `cell run --json` (and of /summary)."""
        return {"parts_per_min": finite_or_none(self.parts_per_min), "placed_per_min": finite_or_none(self.placed_per_min),
                "sustainable_per_min": finite_or_none(self.sustainable_per_min),
                "mean_cycle_s": finite_or_none(self.mean_cycle), "utilisation": finite_or_none(self.utilisation),
                "longest_queue": self.longest_queue, "longest_queue_at_s": finite_or_none(self.longest_queue_at),
                "buffer": self.buffer, "conveyor_rate_per_min": self.conveyor_rate_per_min, "teach_s": self.teach_s,
                "production_start_s": self.start, "production_end_s": self.end, "overflow": self.overflow,
                "cycles": [p.to_dict() for p in self.parts],
                **({} if self.arrival_rate_per_min is None else {"arrival_rate_per_min": self.arrival_rate_per_min})}

    def line(self) -> str:
        """One line for the table."""
        queue = f"longest queue {self.longest_queue} (buffer {self.buffer})"
        feed = (f"the conveyor's {self.conveyor_rate_per_min:g}/min" if self.arrival_rate_per_min is None
                else f"the feed's arrivals ({self.arrival_rate_per_min:.3g}/min)")
        head = (f"throughput: {self.parts_per_min:.1f} parts/min at {feed}; "
                f"sustainable {self.sustainable_per_min:.1f}/min (mean cycle {self.mean_cycle:.2f} s); "
                f"arm busy {100 * self.utilisation:.0f} %; {queue}; teach {self.teach_s:.1f} s")
        return head + (f"\nSTOPPED: {self.overflow}" if self.overflow else "")


def overflow_message(queue: int, buffer: int, at: float, rate_per_min: float, cycles) -> str:
    """The error of a conveyor that outruns the arm, with the rate the cell can sustain."""
    mean = sum(c.cycle for c in cycles) / len(cycles)
    return (f"the conveyor outruns the arm: {queue} parts waited at the belt's end at t = {at:.2f} s, more than its buffer "
            f"of {buffer}; the conveyor brings {rate_per_min:g} parts/min, the cell sustains {60.0 / mean:.1f} parts/min "
            f"(a cycle takes {mean:.2f} s on average)")

"""What a run returns: a verdict per part and the run's, with timings — and the `cell run --json` object."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum


class PartFailure(str, Enum):
    """Why a part was not placed, as data (the outcome's ``reason`` says it in words, with the numbers)."""

    NO_THROW = "no_throw"  # the compiler found no clear, feasible throw
    TARGET_NOT_PLACED = "target_not_placed"  # the part it mates with was not placed
    LEARNING_FAILED = "learning_failed"  # learning ended without a measured trial to throw
    NOT_THROWN = "not_thrown"  # learning did not converge, and its best trial is too far off to throw
    COLLISION = "collision"  # it hit something in flight
    NEVER_LANDED = "never_landed"  # it never touched its target
    NOT_AT_REST = "not_at_rest"  # still moving at the end of the landing
    OFF_TARGET = "off_target"  # it came to rest beyond the landing tolerance
    MOVED = "moved"  # placed, then moved out of tolerance by a later throw
    MISLOADED = "misloaded"  # it settled out of pose on the arm when loaded from the conveyor: not thrown
    CONVEYOR_OVERFLOW = "conveyor_overflow"  # the queue at the belt's end outgrew its buffer: the run stopped before it


@dataclass(frozen=True)
class PartOutcome:
    """The verdict of one throw goal.

    Attributes
    ----------
    order : the goal's place in the throwing order (from 1).
    part, target : the part's name and where it was meant to go (a nest, or the step it mates as).
    success : it came to rest in its target within the landing tolerance, no collision in flight.
    trials : learning throws made (the production throw not counted).
    position_error, angle_error : m, rad — the rest pose (or the ideal capture pose) against the goal
        (for a mate: against its place on the target as the target really lies); NaN without a landing.
    collision : "<part> hit <body> at <t> s after release", or None.
    reason : why it failed (None on success); ``failure`` the same as data.
    learned : the learning converged (measured error within tolerance, confirmed).
    capture : the landing model used.
    details : JSON-ready extras (contacts, learning reason, rest speed, faults, camera totals, ...).
    faults : what went wrong on the way, whether or not the part was placed: {"kind", "trial", "detail"}
        each, kind one of :data:`cell.learn.issues.KINDS`, trial None for the production throw or the compile.
    """

    order: int
    part: str
    target: str
    success: bool
    trials: int
    position_error: float = math.nan
    angle_error: float = math.nan
    collision: str | None = None
    reason: str | None = None
    learned: bool = False
    capture: str = ""
    details: dict = field(default_factory=dict, compare=False)
    faults: tuple[dict, ...] = field(default=(), compare=False)
    failure: PartFailure | None = None

    def to_dict(self) -> dict:
        """The part object of `cell run --json`."""
        final = None
        if math.isfinite(self.position_error):
            final = {"position_mm": self.position_error * 1e3, "phi_deg": math.degrees(self.angle_error)}
        return {"part": self.part, "target": self.target, "success": self.success, "trials": self.trials,
                "final_error": final, "collision": self.collision, "reason": self.reason}


@dataclass(frozen=True)
class Timing:
    """Wall time [s] by stage; ``plan`` and ``simulate`` are inside learning and production."""

    load: float = 0.0
    compile: float = 0.0
    plan: float = 0.0
    simulate: float = 0.0
    log: float = 0.0
    render: float = 0.0
    total: float = 0.0

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("load", "compile", "plan", "simulate", "log", "render", "total")}


@dataclass(frozen=True)
class RunResult:
    job: str
    log: str
    capture: str
    parts: tuple[PartOutcome, ...]
    timing: Timing
    seed: int
    interrupted: bool = False
    throughput: object = None  # cell.run.throughput.Throughput (None: no conveyor, or interrupted before production)
    log_error: str | None = None  # the machine refused a write of the log: where it is cut (the run stopped there)

    @property
    def success(self) -> bool:
        return bool(self.parts) and all(p.success for p in self.parts) and not self.interrupted and not self.log_error

    @property
    def faults(self) -> list[dict]:
        """Every part's faults, each with its part: {"order", "part", "kind", "trial", "detail"}."""
        return [{"order": p.order, "part": p.part, **f} for p in self.parts for f in p.faults]

    def to_dict(self) -> dict:
        """The `cell run --json` object (the issue's keys), plus capture, seed, the time split and the faults."""
        return {"job": self.job, "log": self.log, "parts": [p.to_dict() for p in self.parts], "success": self.success,
                "wall_time_s": self.timing.total, "capture": self.capture, "seed": self.seed,
                "timing_s": self.timing.to_dict(), "faults": self.faults,
                "throughput": None if self.throughput is None else self.throughput.to_dict(),
                **({"log_error": self.log_error} if self.log_error else {})}


def format_table(result: RunResult) -> str:
    """The summary table for people."""
    head = f"{'#':>2}  {'part':<8} {'target':<14} {'trials':>6} {'pos [mm]':>9} {'φ [°]':>7} {'wait':>5} {'cycle [s]':>9}  verdict"
    lines = [head, "-" * 88]
    cycles = {c.order: c for c in result.throughput.parts} if result.throughput is not None else {}
    for p in result.parts:
        pos = f"{p.position_error * 1e3:9.2f}" if math.isfinite(p.position_error) else f"{'—':>9}"
        ang = f"{math.degrees(p.angle_error):7.2f}" if math.isfinite(p.angle_error) else f"{'—':>7}"
        c = cycles.get(p.order)
        times = f"{c.phases['wait']:5.2f} {c.cycle:9.2f}" if c is not None else f"{'—':>5} {'—':>9}"
        verdict = "placed" if p.success else f"FAILED: {p.reason}"
        lines.append(f"{p.order:>2}  {p.part:<8} {p.target:<14} {p.trials:>6} {pos} {ang} {times}  {verdict}")
        for f in p.faults:
            where = "" if f["trial"] is None else f"trial {f['trial']}: "  # else the detail says where
            lines.append(f"{'':>4}! {where}{f['kind']}: {f['detail']}")
    t = result.timing
    ok = sum(p.success for p in result.parts)
    lines.append(f"{result.job}: {ok}/{len(result.parts)} placed (capture: {result.capture}), {t.total:.1f} s "
                 f"(compile {t.compile:.1f}, plan {t.plan:.1f}, simulate {t.simulate:.1f}, log {t.log:.1f}, "
                 f"render {t.render:.1f}); log {result.log}" + ("; INTERRUPTED" if result.interrupted else "")
                 + ("; LOG CUT SHORT" if result.log_error else ""))
    if result.throughput is not None:
        lines.append(result.throughput.line())
    return "\n".join(lines)

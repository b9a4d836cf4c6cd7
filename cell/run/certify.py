"""Certify a trial's planned flight against the cell before it is thrown, as the compiler certifies a goal's.

The compiler sweeps the nominal flight of every goal's plan against the
cell (its pallets with the target nest's pocket split out, fixtures,
obstacles, and the arm braked after the release:
:func:`cell.task.compile.compiler.solve_goal`). A trial throws a *virtual*
goal's plan instead, and a virtual goal predicted from other nests may lie
centimetres from the goal (a right-of-arm nest of ``tools/bench_run.py``:
+85 mm, +15°): its flight is another flight. :class:`FlightCertifier`
sweeps that nominal flight the same way — the same pieces, bodies, braked
arm and tolerance, in the cell as the teach phase throws into it (no parts
placed) — against everything but the target itself (its pallet, the nest's
pocket, the part it mates with). The correction moves the aim *relative to
the target*: a virtual goal 85 mm above a nest, or 37 mm beside and 13 mm
below it, is what "the plant falls short there" means, and its nominal
flight ends in the air or in the target's wall by construction. Where the
plant's flight comes down on the target is what the correction is for, and
the flight it reaches is the goal's own, which the compiler certified; what
a correction carried from elsewhere can do is send the flight through
another pallet, a fixture, an obstacle or the braked arm on its way — seen:
the sorting demo's second throw, started from the first throw's
correction, hit pallet_A — and that is what this sweep refuses.
"""

from __future__ import annotations

from cell.task.compile.compiler import CompileOptions, flying_pieces
from cell.task.geometry.braked_arm import BrakedArm
from cell.task.geometry.clearance import Motion, sweep

TARGET_KINDS = ("target", "pocket", "mate")  # cell.task.geometry.clearance.Body.kind of the target's own bodies


class FlightCertifier:
    """``certifier(plan)``: None when the plan's nominal flight clears the cell, else why not (one line)."""

    def __init__(self, pieces, bodies, arm: BrakedArm | None, model, tol: float = CompileOptions().final_tol):
        self.pieces, self.bodies, self.arm, self.model, self.tol = pieces, tuple(bodies), arm, model, tol

    @classmethod
    def for_goal(cls, job, goal, model) -> FlightCertifier | None:
        """The certifier of a compiled ``goal``'s trials in ``job``'s empty cell (None: a target it cannot name —
        an assembly step onto a part that is not in the teach phase's cell)."""
        scene = job.scene
        if job.data.sort is not None:
            target = next((n for n in scene.nests if n.name == goal.target), None)
        else:
            onto = job.data.assemble[goal.order - 1].onto
            target = next((f for f in scene.fixtures if f.name == onto), None)
        if target is None:
            return None
        part = job.parts[goal.part]
        others = tuple(b for b in scene.bodies(job.margin, target) if b.kind not in TARGET_KINDS)
        return cls(flying_pieces(part, goal.resting_pose), others, BrakedArm.of(job.layout, model, job.margin), model)

    def __call__(self, plan) -> str | None:
        if not plan.feasible or plan.release is None:
            return "no plan"
        r = plan.release
        u = (r.theta, r.theta_dot, r.radius, r.flight_time)
        bodies = self.bodies if self.arm is None else (*self.bodies, self.arm.body(u))
        report = sweep(self.pieces, Motion.flight(u, self.model.d, self.model.gravity), bodies, tol=self.tol)
        if report.clear:
            return None
        worst = report.bounding
        return f"its planned flight hits {worst.name} (by {-worst.slack * 1e3:.2f} mm)"

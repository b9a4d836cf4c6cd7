"""What a compile finds out about one goal that does not depend on its scene — and what its flights' sweeps found.

For one goal (a part, its resting pose, the target's (x, y, φ)) the compiler asks the planner for the ẏ
windows, the release of every ẏ it probes, the score (:func:`cell.plan.windows.margin_at`) and the plan of
the ẏ picked; none of that depends on the bodies of the cell. The clearance of each probed flight does, but
body by body: the verdicts (:class:`~cell.task.geometry.clearance.BodyVerdict`) are kept by body digest, so
a flight meeting the same body again — in the solving pass after the scoring pass, or in the next compile
after an edit elsewhere in the cell — is not swept against it again.

:class:`GoalWork` holds all of it for one goal; the compile's scoring workers send theirs back, and the
compile cache (:mod:`.cache`) keeps it on disk.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cell.model import ThrowModel
from cell.plan import PlanResult
from cell.plan.windows import YdotWindows


@dataclass
class GoalWork:
    """One goal's planner work and sweep verdicts (see the module docstring).

    Attributes
    ----------
    windows : the planner's ẏ windows (None: not yet asked for).
    releases : ẏ [m/s] → (release u (4,), the braked arm's body after it) or None (no release reaches the goal).
    verdicts : sweep tolerance [m] → ẏ → body digest → BodyVerdict.
    plans : ẏ → the plan of (x, y, φ, ẏ).
    margins : ẏ → the best smallest margin of any throw to (x, y, φ, ẏ) (the assignment's score).
    clear : ((lo, hi), ...) [m/s] the feasible, clear windows first found for it (in the static cell, by the
        scoring): where another scene's or a neighbouring goal's window ends are looked for first. A hint
        only, never an answer: not kept on disk.
    """

    windows: YdotWindows | None = None
    releases: dict = field(default_factory=dict)
    verdicts: dict = field(default_factory=dict)
    plans: dict[float, PlanResult] = field(default_factory=dict)
    margins: dict[float, float] = field(default_factory=dict)
    clear: tuple[tuple[float, float], ...] | None = None

    def book(self, tol: float) -> dict:
        """The verdicts at sweep tolerance ``tol`` (ẏ → body digest → BodyVerdict), to read and add to."""
        return self.verdicts.setdefault(float(tol), {})

    def merge(self, other: GoalWork) -> None:
        """Take in what ``other`` (found for the same goal, elsewhere) knows and this does not."""
        if self.clear is None:
            self.clear = other.clear
        if self.windows is None:
            self.windows = other.windows
        elif other.windows is not None:
            for i, m in other.windows.known.items():
                self.windows.known.setdefault(i, m)
        for mine, theirs in ((self.releases, other.releases), (self.plans, other.plans), (self.margins, other.margins)):
            for k, v in theirs.items():
                mine.setdefault(k, v)
        for tol, flights in other.verdicts.items():
            book = self.book(tol)
            for ydot, known in flights.items():
                here = book.setdefault(ydot, {})
                for digest, verdict in known.items():
                    here[digest] = verdict.merged(here.get(digest))

    def payload(self) -> dict:
        """A form :func:`.cache.encode` stores (the windows without their model)."""
        w = self.windows
        windows = None if w is None else {"x": w.x, "y": w.y, "phi": w.phi, "windows": w.windows, "grid": w.grid,
                                          "feasible": w.feasible, "known": dict(w.known)}
        return {"windows": windows, "releases": self.releases, "verdicts": self.verdicts, "plans": self.plans,
                "margins": self.margins}

    @classmethod
    def from_payload(cls, data: dict, model: ThrowModel) -> GoalWork:
        """The work :meth:`payload` stored, its windows given the model again; ValueError if it is not that."""
        if not isinstance(data, dict) or set(data) != {"windows", "releases", "verdicts", "plans", "margins"}:
            raise ValueError("not the work of a goal")
        w = data["windows"]
        windows = None if w is None else YdotWindows(
            float(w["x"]), float(w["y"]), float(w["phi"]), tuple(tuple(map(float, v)) for v in w["windows"]),
            np.asarray(w["grid"], float), np.asarray(w["feasible"], bool), {int(i): float(m) for i, m in w["known"].items()},
            model)
        work = cls(windows, dict(data["releases"]), dict(data["verdicts"]), dict(data["plans"]), dict(data["margins"]))
        if not all(isinstance(p, PlanResult) for p in work.plans.values()):
            raise ValueError("a plan that is not a plan")
        return work

"""The ẏ windows of a goal: where the arm can throw *and* the flight clears the cell (the rules: :mod:`.ydot_rules`).

For a goal (x, y, φ) the planner's ẏ-window query
(:func:`cell.plan.ydot_windows`) says where a feasible arm motion exists.
Inside those windows the flight of the release the planner would use (the
one with the best margin, when several reach the goal) is swept against the
cell (:func:`cell.task.geometry.clearance.sweep`) on a grid of ẏ; the clearance
windows' ends are bisected and each end names the body that blocks beyond
it. The goal's windows are the intersection, each side bounded either by
the arm (``"arm"``) or by a body.

The grid in ẏ is sampled (``step``), so a blocked stretch of ẏ narrower
than a step could go unseen inside a window: the ẏ finally chosen is always
swept again on its own, and its clearance is certified.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from cell.model import ThrowModel
from cell.model.bisection import bisect_edge
from cell.plan import YdotWindows, ydot_windows
from cell.plan.convex import ConvexOptions, best_motion

from ..geometry.braked_arm import NAME as ARM_BODY
from ..geometry.braked_arm import BrakedArm
from ..geometry.clearance import ClearanceReport, LazySweep, Motion

ARM = "arm"


@dataclass(frozen=True)
class Verdict:
    """What a probe's sweep found about the bodies it swept: all clear or not, and the obstacle clearance capped
    at every cap asked (cap → ``min(obstacle_slack, cap)``) [m]."""

    clear: bool
    capped: dict[float, float]


class _KnownAndRest:
    """A flight's sweep when a :class:`Verdict` on some of its bodies is known: only the others are swept.

    Every body's search is independent of the others', so "clear" is the verdict's and the rest's, and the
    capped clearance the smaller of the two: the answers of one sweep of them all. A report, when asked for,
    sweeps every body (``everything``).
    """

    def __init__(self, verdict: Verdict, rest: LazySweep | None, everything):
        self.verdict, self.rest, self._everything, self._all = verdict, rest, everything, None
        self.capped: dict[float, float] = {}

    def _sweep_all(self) -> LazySweep:
        if self._all is None:
            self._all = self._everything()
        return self._all

    def clear(self) -> bool:
        return self.verdict.clear and (self.rest is None or self.rest.clear())

    def obstacle_slack_capped(self, cap: float) -> float:
        if cap not in self.capped:
            if cap in self.verdict.capped:
                known = self.verdict.capped[cap]
                self.capped[cap] = known if self.rest is None else min(known, self.rest.obstacle_slack_capped(cap))
            else:
                self.capped[cap] = self._sweep_all().obstacle_slack_capped(cap)
        return self.capped[cap]

    def report(self) -> ClearanceReport:
        return self._sweep_all().report()


@dataclass(frozen=True, eq=False)
class Probe:
    """One ẏ tried: the release the planner would use (None: the arm cannot), its flight's clearance.

    ``vx`` is the horizontal velocity [m/s] (constant in flight), NaN without a release. The flight's sweep
    (``flight``) runs only as far as what is asked of the probe needs (:class:`LazySweep`): whether it is
    clear (``ok``) settles most bodies in a round or two; its clearance report, in full, only when asked.
    """

    ydot: float
    u: np.ndarray | None
    flight: LazySweep | _KnownAndRest | None = field(default=None, repr=False)
    vx: float = np.nan

    @cached_property
    def ok(self) -> bool:
        return self.u is not None and self.flight is not None and self.flight.clear()

    @property
    def clearance(self) -> ClearanceReport | None:
        """The flight's certified clearance to every body (None without a release)."""
        return None if self.flight is None else self.flight.report()

    @property
    def slack(self) -> float:
        return -np.inf if self.clearance is None else self.clearance.slack

    @property
    def obstacle_slack(self) -> float:
        """Slack from the obstacles only: what the ``clear`` rule maximises (the target needs only no contact)."""
        return -np.inf if self.clearance is None else self.clearance.obstacle_slack

    def obstacle_slack_capped(self, cap: float) -> float:
        """``min(obstacle_slack, cap)`` [m], without refining what lies beyond ``cap``."""
        return -np.inf if self.flight is None else self.flight.obstacle_slack_capped(cap)

    def verdict(self) -> Verdict | None:
        """What this probe's sweep found (None without a flight), for a prober of the same goal among more bodies."""
        return None if self.flight is None else Verdict(self.ok, dict(self.flight.capped))

    @property
    def descent(self) -> float:
        """Angle of the velocity at the goal below the horizontal [rad] (π/2: straight down)."""
        return -np.inf if self.u is None else float(np.arctan2(-self.ydot, abs(self.vx)))


@dataclass(frozen=True)
class Window:
    """A feasible, clear interval of ẏ [m/s] and what bounds it on each side."""

    lo: float
    hi: float
    lo_bound: str
    hi_bound: str

    def __contains__(self, ydot: float) -> bool:
        return self.lo <= ydot <= self.hi


@dataclass(frozen=True)
class GoalWindows:
    """The ẏ windows of one goal: the arm's, the clear ones inside them, and every probe made."""

    arm: YdotWindows
    windows: tuple[Window, ...]
    probes: tuple[Probe, ...]


class Prober:
    """Sweeps the flight to (x, y, φ, ẏ) of one part against fixed bodies; remembers what it tried.

    ``releases`` (ẏ → (release u, the arm braked after it) or None: the arm cannot) holds what does not
    depend on the bodies; ``known`` (the names of some of the bodies, the sweep tolerance, ẏ → :class:`Verdict`)
    what a prober of the same goal among those bodies alone found: at those ẏ only the other bodies are swept.
    The compiler hands every prober of one goal the same ``releases``, and its solving pass the scoring pass's
    verdicts, so that each release is found and each body swept once.
    """

    def __init__(self, model: ThrowModel, pieces, bodies, x: float, y: float, phi: float, tol: float = 2e-4,
                 options: ConvexOptions = ConvexOptions(), arm: BrakedArm | None = None, releases: dict | None = None,
                 known: tuple[tuple[str, ...], float, dict] | None = None):
        self.model, self.pieces, self.bodies = model, tuple(pieces), tuple(bodies)
        self.arm = arm  # the arm after each release, swept with the fixed bodies (None: not counted)
        self.goal = (float(x), float(y), float(phi))
        self.tol, self.options = tol, options
        self.seen: dict[float, Probe] = {}
        self.releases = {} if releases is None else releases
        names, known_tol, verdicts = known if known is not None else ((), None, {})
        same_arm = (arm is None) == (ARM_BODY not in names)
        self.verdicts = verdicts if known_tol == tol and same_arm else {}
        self.rest = tuple(b for b in self.bodies if b.name not in set(names))  # what the verdicts do not cover

    def release(self, ydot: float) -> np.ndarray | None:
        """The release the planner would use for ẏ (the best margin if several reach the goal), or None."""
        roots = self.model.feasible_releases([*self.goal, ydot])
        if not roots:
            return None
        if len(roots) == 1:
            return roots[0].u
        scored = [(best_motion(self.model, r.u, self.options, final=False)[0].solution.objective, i)
                  for i, r in enumerate(roots)]
        return roots[max(scored)[1]].u

    def bodies_for(self, u) -> tuple:
        """What the flight of release u must clear: the fixed bodies and the arm braked after it."""
        return self.bodies if self.arm is None else (*self.bodies, self.arm.body(u))

    def known(self) -> tuple[tuple[str, ...], float, dict]:
        """What this prober found, as another prober of the same goal takes it (``known``)."""
        verdicts = {v: p.verdict() for v, p in self.seen.items() if p.flight is not None}
        return tuple(b.name for b in self.bodies) + ((ARM_BODY,) if self.arm is not None else ()), self.tol, verdicts

    def __call__(self, ydot: float) -> Probe:
        ydot = float(ydot)
        if ydot not in self.seen:
            if ydot not in self.releases:
                u = self.release(ydot)
                self.releases[ydot] = None if u is None else (u, None if self.arm is None else self.arm.body(u))
            released = self.releases[ydot]
            probe = Probe(ydot, None, None)
            if released is not None:
                u, arm = released
                motion = Motion.flight(u, self.model.d, self.model.gravity)
                bodies = self.bodies if arm is None else (*self.bodies, arm)

                def everything(bodies=bodies, motion=motion):
                    return LazySweep(self.pieces, motion, bodies, tol=self.tol)

                verdict = self.verdicts.get(ydot)
                if verdict is None:
                    flight = everything()
                else:  # (the braked arm was among the bodies of the verdict)
                    flight = _KnownAndRest(verdict, LazySweep(self.pieces, motion, self.rest, tol=self.tol)
                                           if self.rest else None, everything)
                probe = Probe(ydot, u, flight, motion.v0[0])
            self.seen[ydot] = probe
        return self.seen[ydot]


def goal_windows(prober: Prober, arm: YdotWindows | None = None, step: float = 0.05, edge_tol: float = 1e-3) -> GoalWindows:
    """The intersection of the arm's windows and the clear ones, each side named (see the module docstring)."""
    model, (x, y, phi) = prober.model, prober.goal
    arm = arm if arm is not None else ydot_windows(model, x, y, phi)
    windows: list[Window] = []
    for lo, hi in arm.windows:
        n = max(int(np.ceil((hi - lo) / step)), 1)
        grid = np.linspace(lo, hi, n + 1)
        probes = [prober(v) for v in grid]
        ok = [p.ok for p in probes]
        k = 0
        while k < len(grid):
            if not ok[k]:
                k += 1
                continue
            j = k
            while j + 1 < len(grid) and ok[j + 1]:
                j += 1
            if k == 0:
                w_lo, b_lo = float(lo), ARM
            else:
                w_lo, b_lo = _edge(prober, grid[k - 1], grid[k], edge_tol)
            if j == len(grid) - 1:
                w_hi, b_hi = float(hi), ARM
            else:
                w_hi, b_hi = _edge(prober, grid[j + 1], grid[j], edge_tol)
            windows.append(Window(w_lo, w_hi, b_lo, b_hi))
            k = j + 1
    return GoalWindows(arm, tuple(windows), tuple(sorted(prober.seen.values(), key=lambda p: p.ydot)))


def _edge(prober: Prober, v_out: float, v_in: float, tol: float) -> tuple[float, str]:
    """Bisect between a blocked and a clear ẏ: (the clear end, the body that blocks just beyond it)."""
    v_in, v_out = bisect_edge(lambda v: prober(v).ok, v_out, v_in, tol)
    blocked = prober(v_out)  # probes are remembered: no new sweep
    if blocked.u is None:
        return float(v_in), ARM  # the arm's margin dips below zero inside its own window
    return float(v_in), blocked.clearance.bounding.name

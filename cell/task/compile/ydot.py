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
from cell.plan.windows import hint_between

from ..geometry.braked_arm import BrakedArm
from ..geometry.clearance import ClearanceReport, FlightSweep, Motion

ARM = "arm"


@dataclass(frozen=True, eq=False)
class Probe:
    """One ẏ tried: the release the planner would use (None: the arm cannot), its flight's clearance.

    ``vx`` is the horizontal velocity [m/s] (constant in flight), NaN without a release. The flight's sweep
    (``flight``) runs only as far as what is asked of the probe needs (:class:`LazySweep`): whether it is
    clear (``ok``) settles most bodies in a round or two; its clearance report, in full, only when asked.
    """

    ydot: float
    u: np.ndarray | None
    flight: FlightSweep | None = field(default=None, repr=False)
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
    depend on the bodies, ``verdicts`` (ẏ → body digest → :class:`~cell.task.geometry.clearance.BodyVerdict`)
    what the flights' sweeps found of each body, at this prober's tolerance. The compiler hands every prober of
    one goal the same dicts (and keeps them on disk), so that each release is found once and each body is swept
    once for each flight: the solving pass sweeps only the parts placed since the scoring pass.
    """

    def __init__(self, model: ThrowModel, pieces, bodies, x: float, y: float, phi: float, tol: float = 2e-4,
                 options: ConvexOptions = ConvexOptions(), arm: BrakedArm | None = None, releases: dict | None = None,
                 verdicts: dict | None = None):
        self.model, self.pieces, self.bodies = model, tuple(pieces), tuple(bodies)
        self.arm = arm  # the arm after each release, swept with the fixed bodies (None: not counted)
        self.goal = (float(x), float(y), float(phi))
        self.tol, self.options = tol, options
        self.seen: dict[float, Probe] = {}
        self.releases = {} if releases is None else releases
        self.verdicts = {} if verdicts is None else verdicts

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
                known = self.verdicts.setdefault(ydot, {})
                probe = Probe(ydot, u, FlightSweep(self.pieces, motion, bodies, self.tol, known), motion.v0[0])
            self.seen[ydot] = probe
        return self.seen[ydot]


def goal_windows(prober: Prober, arm: YdotWindows | None = None, step: float = 0.05, edge_tol: float = 1e-3,
                 hints=()) -> GoalWindows:
    """The intersection of the arm's windows and the clear ones, each side named (see the module docstring).

    ``hints``: ẏ [m/s] where clear windows' ends are expected (this goal's in another scene, a neighbour's):
    each end's bisection looks there first, for the same end (:func:`~cell.model.bisection.bisect_edge`).
    """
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
                w_lo, b_lo = _edge(prober, grid[k - 1], grid[k], edge_tol, hints)
            if j == len(grid) - 1:
                w_hi, b_hi = float(hi), ARM
            else:
                w_hi, b_hi = _edge(prober, grid[j + 1], grid[j], edge_tol, hints)
            windows.append(Window(w_lo, w_hi, b_lo, b_hi))
            k = j + 1
    return GoalWindows(arm, tuple(windows), tuple(sorted(prober.seen.values(), key=lambda p: p.ydot)))


def _edge(prober: Prober, v_out: float, v_in: float, tol: float, hints=()) -> tuple[float, str]:
    """Bisect between a blocked and a clear ẏ: (the clear end, the body that blocks just beyond it)."""
    v_in, v_out = bisect_edge(lambda v: prober(v).ok, v_out, v_in, tol, guess=hint_between(hints, v_out, v_in))
    blocked = prober(v_out)  # probes are remembered: no new sweep
    if blocked.u is None:
        return float(v_in), ARM  # the arm's margin dips below zero inside its own window
    return float(v_in), blocked.clearance.bounding.name

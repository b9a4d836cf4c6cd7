"""The ẏ rules of a job: each picks a ẏ inside a goal's feasible, clear windows (:mod:`.ydot`) and says why.

Every rule meets one protocol, :class:`YdotRule`: a ``name`` (what the
compiled goal calls it), whether the compiler may move its ẏ inward when the
planner cannot plan the ẏ picked (``movable``), and ``pick``.

- ``apex`` ẏ = 0, and an explicit ``ydot_mps``: that ẏ, when a window holds it
  (:class:`FixedYdot`);
- ``clear``: the ẏ of the largest clearance from everything but the target,
  counted up to ``cap`` (beyond that the planner's margin decides: a throw at
  the very edge of what the arm can do buys nothing once the flight is well
  clear) (:class:`ClearestYdot`);
- ``vertical``: the steepest descent (largest angle of the velocity below
  the horizontal) — in practice the most negative ẏ the arm reaches
  (:class:`SteepestYdot`).

The last two maximise a value over the windows (:class:`_Maximised`): at every
ẏ probed inside, at each window's ends taken ``inset`` inside (where the
margin is not zero), then by a bounded scalar search in each window.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np
from scipy.optimize import minimize_scalar

from .ydot import GoalWindows, Prober


class YdotRule(Protocol):
    """Picks ẏ [m/s] in a goal's windows: (ẏ, why), or (None, why not)."""

    name: str
    movable: bool

    def pick(self, gw: GoalWindows, prober: Prober) -> tuple[float | None, str]: ...


def ydot_rule(rule: str | float, cap: float, inset: float = 0.01) -> YdotRule:
    """The rule a job names: a word (``apex``, ``clear``, ``vertical``) or an explicit ẏ [m/s].

    ``cap`` [m]: the clearance beyond the margin that ``clear`` still pays for; ``inset`` [m/s]: how far inside a
    window's side the rules whose optimum lies on it take it.
    """
    if rule == "apex":
        return FixedYdot(0.0, "apex")
    if isinstance(rule, (int, float)) and not isinstance(rule, bool):
        return FixedYdot(float(rule))
    if rule == "clear":
        return ClearestYdot(cap, inset)
    if rule == "vertical":
        return SteepestYdot(inset)
    raise ValueError(f"unknown ẏ rule {rule!r}")


def pick(rule: YdotRule, gw: GoalWindows, prober: Prober) -> tuple[float | None, str]:
    """The ẏ ``rule`` picks in the goal's windows and why; without a window, why there is none."""
    if not gw.windows:
        return None, no_window(gw)
    return rule.pick(gw, prober)


@dataclass(frozen=True)
class FixedYdot:
    """A ẏ given in advance: the apex (0) or an explicit value, taken when a window holds it."""

    value: float
    name: str = "explicit"
    movable: ClassVar[bool] = False  # the job asked for this very ẏ

    def pick(self, gw: GoalWindows, prober: Prober) -> tuple[float | None, str]:
        apex = self.name == "apex"
        if any(self.value in w for w in gw.windows):
            return self.value, "apex: ẏ = 0" if apex else f"explicit ẏ = {self.value:g} m/s"
        shown = ", ".join(f"[{w.lo:.3f}, {w.hi:.3f}]" for w in gw.windows)
        what = "the apex (ẏ = 0)" if apex else f"ẏ = {self.value:g} m/s"
        return None, f"{what} lies outside the feasible, clear window(s) {shown} m/s"


class _Maximised:
    """A rule that maximises a value of ẏ over the windows (see the module docstring)."""

    inset: float
    movable: ClassVar[bool] = True  # its optimum may move inward, where the planner finds a throw

    def objective(self, gw: GoalWindows, prober: Prober) -> Callable[[float], float]:
        raise NotImplementedError

    def why(self, ydot: float, best: float, prober: Prober) -> str:
        raise NotImplementedError

    def pick(self, gw: GoalWindows, prober: Prober) -> tuple[float | None, str]:
        value_of = self.objective(gw, prober)
        best_v, best = None, -np.inf
        for w in gw.windows:
            inset = self.inset
            lo, hi = (w.lo + inset, w.hi - inset) if w.hi - w.lo > 2 * inset else ((w.lo + w.hi) / 2,) * 2
            for v in [p.ydot for p in gw.probes if lo <= p.ydot <= hi] + [lo, hi]:
                val = value_of(v)
                if val > best:
                    best_v, best = v, val
            if hi > lo:
                res = minimize_scalar(lambda v: -value_of(float(v)), bounds=(lo, hi), method="bounded",
                                      options={"xatol": 1e-3, "maxiter": 25})
                if -res.fun > best:
                    best_v, best = float(res.x), -float(res.fun)
        return best_v, self.why(best_v, best, prober)


@dataclass(frozen=True)
class ClearestYdot(_Maximised):
    """``clear``: the clearance beyond the margin counts up to ``cap`` [m]; among the ẏ that reach it, the best
    arm margin (a flight that is clear enough gains nothing by a throw at the edge of what the arm can do)."""

    cap: float
    inset: float = 0.01
    name: ClassVar[str] = "clear"

    def objective(self, gw: GoalWindows, prober: Prober) -> Callable[[float], float]:
        cap = self.cap

        def value_of(v: float) -> float:
            probe = prober(v)
            if not probe.ok:
                return -np.inf
            return probe.obstacle_slack_capped(cap) + 1e-2 * cap * gw.arm.margin_interp(v, missing=-1.0)

        return value_of

    def why(self, ydot: float, best: float, prober: Prober) -> str:
        slack = prober(ydot).obstacle_slack
        if slack >= self.cap:
            return f"clear by {slack * 1e3:.1f} mm beyond the margin (at least {self.cap * 1e3:.1f}), with the best arm margin"
        return f"largest clearance: {slack * 1e3:.1f} mm beyond the margin"


@dataclass(frozen=True)
class SteepestYdot(_Maximised):
    """``vertical``: the steepest descent at the goal the arm reaches with a clear flight."""

    inset: float = 0.01
    name: ClassVar[str] = "vertical"

    def objective(self, gw: GoalWindows, prober: Prober) -> Callable[[float], float]:
        def value_of(v: float) -> float:
            probe = prober(v)
            return probe.descent if probe.ok else -np.inf

        return value_of

    def why(self, ydot: float, best: float, prober: Prober) -> str:
        return f"steepest approach: {np.degrees(best):.1f}° below the horizontal"


def no_window(gw: GoalWindows) -> str:
    """Why a goal has no feasible, clear ẏ: the arm reaches it with none, or every throw it can make is blocked."""
    if not gw.arm.windows:
        return "the arm reaches (x, y, φ) with no ẏ at all (no feasible motion for any release)"
    arm = ", ".join(f"[{lo:.3f}, {hi:.3f}]" for lo, hi in gw.arm.windows)
    blocked: dict[str, float] = {}  # body → the least it blocks by, over every throw tried
    for p in gw.probes:
        if p.clearance is not None and not p.clearance.clear:
            for b in p.clearance.blocking:
                blocked[b.name] = max(blocked.get(b.name, -np.inf), b.slack)
    names = ", ".join(f"{name} (by {-s * 1e3:.1f} mm at least)" for name, s in sorted(blocked.items(), key=lambda kv: kv[1]))
    return f"every throw the arm can make (ẏ in {arm} m/s) is blocked: {names or 'no clear flight'}"

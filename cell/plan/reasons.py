"""Why a goal is out of reach, in one line a user can act on."""

from __future__ import annotations


from ..model import FlightRoot, ThrowModel


def _excess(root: FlightRoot, model: ThrowModel) -> float:
    """How far a release lies outside the box, each limit normalised by its range."""
    b = model.box
    theta, w, r, T = root.u
    out = max(0.0, b.theta_min - theta, theta - b.theta_max) / (b.theta_max - b.theta_min)
    out += max(0.0, w - b.theta_dot_max) / b.theta_dot_max
    out += max(0.0, b.radius_min - r, r - b.radius_max) / b.radius_max
    out += max(0.0, T - b.flight_time_max) / b.flight_time_max
    return out


def unreachable_reason(roots: list[FlightRoot], model: ThrowModel) -> str:
    """The limits broken by the closest release, or that no flight reaches the goal at all."""
    if not roots:
        return (
            f"no ballistic flight from the arm reaches the goal "
            f"(searched flight times up to {model.flight_time_max:.2f} s)"
        )
    nearest = min(roots, key=lambda rt: _excess(rt, model))
    extra = "" if len(roots) == 1 else f" (closest of {len(roots)} releases that reach the goal)"
    return "; ".join(nearest.violations) + extra


__all__ = ["unreachable_reason"]

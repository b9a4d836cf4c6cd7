"""Reading the dynamic grasp and the release from the plant's contact forces and relative motion.

Before release the part must move rigidly with the arm (the paper's
*dynamic grasp*, eqs 4–6). The plant tells how it really went:

- ``rolled_A`` / ``rolled_B``: the part turned relative to the arm about the
  outer / inner end of its resting edge (clockwise relative rotation lifts the
  inner end B: rolling about A; counter-clockwise: about B), with the plate's
  load gathered at that end;
- ``lifted``: the part rose off the thin plate without turning (N < 0);
- ``slipped``: it slid along the arm (friction lost its hold before a stopper caught it);
- ``held``: none of these.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .record import GraspReport, SeparationReport


@dataclass(frozen=True)
class GraspTolerances:
    """Thresholds of the grasp detector, each with its reason.

    Contact compliance alone tilts the block by ~1e-4 rad and sinks it by
    tens of µm under the largest loads of a throw: the thresholds sit an order
    of magnitude above that and well below what the camera could resolve.
    """

    tilt_rad: float = np.radians(0.25)
    lift_m: float = 2e-4
    # Tangential contact compliance lets a held part creep ~0.2 mm along the plate.
    slide_m: float = 5e-4


GRASP_TOL = GraspTolerances()


def relative_pose(theta, state) -> np.ndarray:
    """(n, 3) the part's CoM (u, v) in the arm frame [m] and its angle relative to the arm [rad]."""
    c, s = np.cos(theta), np.sin(theta)
    x, y = state[:, 0], state[:, 1]
    return np.stack([c * x + s * y, -s * x + c * y, state[:, 2] - theta], axis=-1)


def classify_grasp(
    t, theta, state, force_plate, moment_plate, start: int, release: int, l_A: float, l_B: float,
    tol: GraspTolerances = GRASP_TOL,
) -> GraspReport:
    """The grasp state over steps ``start`` … ``release`` (exclusive).

    Parameters
    ----------
    t, theta : (n,) plant clock [s], joint angle [rad].
    state : (n, 6) the part's plane state.
    force_plate : (n,) N — normal force from the thin plate.
    moment_plate : (n,) N m — Σ F_i u_i of the plate's contact forces about the part's CoM
        (u along the arm), so the centre of pressure is moment / force.
    start, release : step indices of the motion start and the commanded release.
    l_A, l_B : m — the resting edge's ends from the CoM along u.
    """
    rel = relative_pose(theta[start:release], state[start:release])
    delta = rel - rel[0]
    slide, lift, tilt = delta[:, 0], delta[:, 1], delta[:, 2]
    fails = {
        "tilt": np.flatnonzero(np.abs(tilt) > tol.tilt_rad),
        "lift": np.flatnonzero(lift > tol.lift_m),
        "slide": np.flatnonzero(np.abs(slide) > tol.slide_m),
    }
    first = {k: v[0] for k, v in fails.items() if v.size}
    extremes = (
        float(slide[np.argmax(np.abs(slide))]),
        float(lift.max(initial=0.0)),
        float(tilt[np.argmax(np.abs(tilt))]),
    )
    if not first:
        return GraspReport("held", float("nan"), "moved rigidly with the arm", *extremes)
    kind = min(first, key=first.get)
    i = first[kind]
    when = float(t[start + i] - t[start])
    f = force_plate[start + i]
    if kind == "tilt":
        about_A = tilt[i] < 0
        end = "A" if about_A else "B"
        share = _load_share(f, moment_plate[start + i], l_A, l_B, about_A)
        detail = f"tilted {np.degrees(abs(tilt[i])):.2f}° about {end} at t = {when * 1e3:.1f} ms; {share}"
        return GraspReport(f"rolled_{end}", when, detail, *extremes)
    if kind == "lift":
        detail = f"rose {lift[i] * 1e3:.2f} mm off the plate at t = {when * 1e3:.1f} ms (plate force {f:.3f} N)"
        return GraspReport("lifted", when, detail, *extremes)
    detail = f"slid {slide[i] * 1e3:+.2f} mm along the arm at t = {when * 1e3:.1f} ms"
    return GraspReport("slipped", when, detail, *extremes)


def _load_share(force: float, moment: float, l_A: float, l_B: float, about_A: bool) -> str:
    if force <= 0:
        return "no load on the plate"
    cop = moment / force  # u of the centre of pressure from the CoM
    # the load on A from the two-point equivalent of the pressure distribution
    share_A = np.clip((cop + l_B) / (l_A + l_B), 0.0, 1.0)
    share = share_A if about_A else 1.0 - share_A
    return f"{share * 100:.0f} % of the plate's load on {'A' if about_A else 'B'}"


def separation(t, theta_dot, state, forces, release: int) -> SeparationReport:
    """When and how the part left the arm after the commanded release (step ``release``).

    ``forces`` is a dict of (n,) normal forces by link name (plate, outer, inner, arm).
    """
    t_rel = t - t[release]
    plate = forces["plate"][release:] > 0
    stopper = (forces["outer"][release:] > 0) | (forces["inner"][release:] > 0)
    touching = plate | stopper | (forces["arm"][release:] > 0)

    def last(mask):  # end of the last contact step after release; 0 when there was none
        idx = np.flatnonzero(mask)
        if not idx.size:
            return 0.0
        return float(t_rel[min(release + idx[-1] + 1, t.size - 1)])

    free = np.flatnonzero(~touching)
    if free.size == 0:
        return SeparationReport(float("nan"), last(plate), last(stopper), float("nan"), float("nan"))
    k = release + free[0]  # first free step
    again = np.flatnonzero(touching[free[0]:])
    recontact = float(t_rel[k + again[0]]) if again.size else float("nan")
    spin_change = float(state[k, 5] - theta_dot[release])
    first_interval = slice(0, free[0])
    plate_end = last(np.concatenate([plate[first_interval], np.zeros(plate.size - free[0], bool)]))
    stopper_end = last(np.concatenate([stopper[first_interval], np.zeros(stopper.size - free[0], bool)]))
    return SeparationReport(float(t_rel[k]), plate_end, stopper_end, spin_change, recontact)

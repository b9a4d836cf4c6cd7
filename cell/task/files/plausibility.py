"""Values that validate but that the cell cannot use: errors for what no run could measure, warnings for the rest.

The schema checks each value against its own rules; this module checks values
against the model of the cell they are in (the limits derived from what the
cell can do are in :mod:`cell.limits` and the schema).

Errors (:func:`marker_problems`, when a part loads), because the camera could
never measure the throw:

- **markers lie on the part**: each within ``max(1 mm, 5 %)`` of the part's size
  of its surface (a marker 1 km off is a typo, not a marker);
- **markers span the part**: in every resting pose, the markers seen in the
  throwing plane must fix the part's orientation. The camera fits each frame's
  pose (x, y, φ) to them; that fit's condition (:func:`pose_fit_condition`: how
  much worse than its position it determines its orientation, φ scaled by the
  part's radius in the plane) must be at most :data:`MAX_MARKER_CONDITION`.
  Coincident markers give infinity: the orientation is unobservable, and the
  learner would act on noise.

Warnings (:class:`~cell.task.files.errors.CellWarning`, errors with ``--strict``),
because the run would go on but mean little:

- the arm cannot **hold** the part (its peak torque against the part's weight
  at the nearest throwing radius), or its own plate, or **spin itself up** to
  half its top speed over its whole joint range;
- the part is too **light** for the plant's contacts: their stiffness rings
  it faster than the plant's step can follow;
- the part is **larger than the arm's plate** (a mesh in mm declared in m);
- the plant's part is **far heavier or lighter** than the model's;
- a **landing tolerance** larger than the pockets it judges.
"""

from __future__ import annotations

import math

import numpy as np

from .axes import R_AP
from .errors import message, warn
from .specs import LayoutSpec, PartSpec
from .units import MM

MAX_MARKER_CONDITION = 100.0  # the pose fit's normal matrix: two markers at ±s need s ≥ a tenth of the part's radius
MARKER_SURFACE_FRACTION, MARKER_SURFACE_MIN_M = 0.05, 1e-3  # a marker lies within max(1 mm, 5 % of the size) of it
MAX_CONTACT_RINGING = 10.0  # ω Δt of the part on a contact point's stiffness (the paper cell's block: 1.3)
PLANT_FACTOR_RANGE = (0.5, 2.0)  # the plant's part against the model's: a mismatch to learn, not another part
SPIN_UP_FRACTION = 0.5  # an arm whose torque cannot spin it up to half its top speed over its joint range cannot throw


# --------------------------------------------------------------------------- errors: the markers


def marker_problems(part: PartSpec) -> list[str]:
    """Every marker problem of a loaded part (see the module docstring), each a one-line message."""
    markers = part.data.markers
    if markers is None:  # the default markers are the corners of the face the camera sees: they span it
        return []
    source, marks = str(part.path), part.marks
    mesh = part.mesh_data
    points = np.array([m.position_mm for m in markers], float) * MM
    size = float(np.max(mesh.extents))
    out = []
    tolerance = max(MARKER_SURFACE_MIN_M, MARKER_SURFACE_FRACTION * size)
    for i, d in enumerate(_surface_distances(mesh, points)):
        if d > tolerance:
            here = ("markers", i, "position_mm")
            out.append(message(source, marks.at(here), here, f"the marker lies {_length(d)} from the part's surface "
                                                             f"(at most {_length(tolerance)}: markers are on the part)"))
    com = np.asarray(mesh.center_mass, float)
    for k, pose in enumerate(part.data.resting_poses):
        R = R_AP(pose)
        q = (R @ (points - com).T)[:2].T  # the markers in the throwing plane, from the CoM
        radius = float(np.max(np.linalg.norm((R @ (np.asarray(mesh.vertices) - com).T)[:2], axis=0)))
        kappa = pose_fit_condition(q, radius)
        if kappa > MAX_MARKER_CONDITION:
            spread = float(np.max(np.linalg.norm(q[:, None] - q[None], axis=2)))
            shown = "infinite" if not math.isfinite(kappa) else f"{kappa:.3g}"
            out.append(message(source, marks.at(("markers",)), ("markers",),
                               f"in pose {pose.name!r} the markers span {_length(spread)} across the throwing plane, on a "
                               f"part {_length(2 * radius)} across: the camera cannot measure its orientation (the pose "
                               f"fit's condition number is {shown}; at most {MAX_MARKER_CONDITION:g}): spread them over the part"))
    return out


def pose_fit_condition(q: np.ndarray, radius: float) -> float:
    """The condition of a planar pose fit to markers ``q`` (k, 2) [m] from the CoM: k / λ_min of its normal matrix.

    Each marker's position depends on (x, y, φ) through [[1, 0, −q_y], [0, 1, q_x]]; φ is scaled by ``radius`` so
    that the three columns are lengths. The position alone has information k (one per marker and axis), so
    k / λ_min is how many times worse than the position the worst-determined combination is: 1 for markers spread
    over the part, ∞ when the orientation is unobservable (all markers at one point). Markers far apart only
    determine the orientation better: they never raise it.
    """
    J = np.zeros((2 * len(q), 3))
    J[0::2, 0] = J[1::2, 1] = 1.0
    J[0::2, 2], J[1::2, 2] = -q[:, 1] / radius, q[:, 0] / radius
    smallest = float(np.linalg.svd(J, compute_uv=False)[-1]) ** 2
    return len(q) / smallest if smallest > 1e-12 * len(q) else math.inf


def _surface_distances(mesh, points: np.ndarray) -> np.ndarray:
    """Each point's distance to the mesh's surface [m] (exact: the nearest point on every triangle)."""
    from .pieces_error import point_mesh_distance

    return point_mesh_distance(np.asarray(points, float), np.asarray(mesh.triangles, float))


def _length(m: float) -> str:
    return f"{m * 1e3:.3g} mm" if m < 1.0 else f"{m:.4g} m"


# --------------------------------------------------------------------------- warnings


def warn_layout(layout: LayoutSpec) -> None:
    """The layout's own warnings: its arm holding its plate, the plant's part factors, landing tolerances."""
    from .nominal import arm_model

    data, source, marks = layout.data, str(layout.path), layout.marks
    arm = arm_model(layout)
    own = abs(arm.first_moment_u) * data.gravity_mps2  # the plate's weight about the pivot, arm horizontal
    peak = float(arm.torque_curve.torques[0])
    here = ("arm", "torque", "peak_Nm")
    if own > peak:
        warn(source, marks.at(here), here, f"the arm's {peak:.3g} N·m cannot hold its own plate horizontal "
                                           f"({own:.3g} N·m, its pivot {data.arm.pivot_offset_mm:g} mm off centre)")
    else:  # the fastest the torque can spin the bare arm up over its whole joint range, from rest
        reach = math.sqrt(2 * peak / arm.inertia * (arm.theta_max - arm.theta_min))
        if reach < SPIN_UP_FRACTION * arm.theta_dot_max:
            warn(source, marks.at(here), here, f"the arm's {peak:.3g} N·m spins its {arm.inertia:.3g} kg·m² up to at most "
                                               f"{math.degrees(reach):.3g} deg/s over its whole joint range, "
                                               f"{100 * reach / arm.theta_dot_max:.2g} % of theta_dot_max_deg_s: it cannot throw")
    low, high = PLANT_FACTOR_RANGE
    for key in ("mass_factor", "inertia_factor"):
        factor = getattr(data.plant.part_error, key)
        if not low <= factor <= high:
            here = ("plant", "part_error", key)
            what = key.split("_")[0]
            warn(source, marks.at(here), here, f"the plant's part has {factor:g}× the {what} the model computes: the "
                                               f"learner corrects a mismatch, not another part (from {low:g} to {high:g})")
    pockets = [p.nests.pocket.width_mm for p in data.pallets]
    tolerance = data.landing.position_tolerance_mm
    if pockets and tolerance >= min(pockets):
        here = ("landing", "position_tolerance_mm")
        warn(source, marks.at(here), here, f"a part up to {tolerance:g} mm from its goal counts as placed, more than the "
                                           f"{min(pockets):g} mm pockets are wide: a part in the wrong place would pass")


def warn_part_on_arm(layout: LayoutSpec, part: PartSpec, where: tuple[str, object, tuple] | None = None) -> None:
    """The part's warnings on this layout's arm and plant: can it be held, simulated, does it fit on the arm.

    ``where``: (file, mark, field path) of the reference to the part (a job's ``parts[i]``), for the message.
    """
    from .nominal import arm_model

    data = layout.data
    arm = arm_model(layout)
    source, marks = str(part.path), part.marks
    mass_key = ("mass_kg",) if part.data.mass_kg is not None else ("density_kgpm3",)
    by = f" (on {layout.path}'s arm" + (f", from {where[0]}:{where[1]}" if where else "") + ")"
    g, r = data.gravity_mps2, arm.radius_min
    need = part.mass * g * r + abs(arm.first_moment_u) * g
    peak = float(arm.torque_curve.torques[0])
    if need > peak:
        warn(source, marks.at(mass_key), mass_key, f"the arm's {peak:.3g} N·m cannot hold {part.mass:.3g} kg at {r:g} m, "
                                                   f"its nearest throwing radius ({need:.3g} N·m needed){by}")
    dt = data.plant.time_step_ms * 1e-3
    for what, stiffness in (("arm", data.plant.contact.stiffness_N_per_mm), ("landing", data.landing.stiffness_N_per_mm)):
        if stiffness is None:
            continue
        ringing = math.sqrt(stiffness / MM / part.mass) * dt
        if ringing > MAX_CONTACT_RINGING:
            lightest = part.mass * (ringing / MAX_CONTACT_RINGING) ** 2
            warn(source, marks.at(mass_key), mass_key, f"the plant cannot simulate a {part.mass:.3g} kg part on its "
                 f"{stiffness:g} N/mm {what} contacts: it would vibrate {ringing:.3g} radians per {dt * 1e3:g} ms step "
                 f"(at most {MAX_CONTACT_RINGING:g}; {lightest:.2g} kg or more at these settings){by}")
            break
    size = float(np.max(part.mesh_data.extents))
    plate = data.arm.plate.length_mm * MM
    if size > plate:
        key = ("mesh", "units") if part.data.mesh is not None else ("shape",)
        warn(source, marks.at(key), key, f"the part is {_length(size)} long, {size / plate:.3g}× the arm's "
                                         f"{_length(plate)} plate: is it in the right units?{by}")

"""Rules of a layout that need geometry: unique names, nothing in the arm's way, every nest within reach.

:func:`check_layout` runs after the schema (from :func:`cell.task.files.load.load_layout`)
and reports every problem at once, each at the key it is about.

- **The arm's swept region.** The arm (its main plate, with the thin plate
  and stoppers on top) turning through its whole joint range is swept with
  the same certified clearance check as a flight (:mod:`cell.task.geometry.clearance`):
  no pallet, fixture, obstacle or the conveyor may touch it.
- **Reach.** A nest is out of reach when no throw passes through its mouth's
  centre at all: for every release angle and radius in the arm's range (on a
  fine grid, with the part's CoM 5–60 mm above the thin plate), the release
  speed a ballistic flight through the point needs, against θ̇_max·ρ. This
  ignores φ and ẏ, so it only rejects nests no throw could ever serve;
  whether a given part reaches a given nest is the compiler's question.
"""

from __future__ import annotations

import numpy as np

from .clearance import Body, Motion, static_distance, sweep
from ..files.errors import CellInputError, message, referred
from ..files.load import LayoutSpec, arm_model, load_part
from ..files.paths import resolve_reference
from .planar import Pose2, rectangle
from .scene import conveyor_pieces, obstacle_pieces, pallet_body, placed_on

_MM = 1e-3
REACH_SLACK = 1.02  # a nest is out of reach when even the best release needs 2 % more speed than the arm has
TOUCH = 5e-5  # m: bodies closer than this count as overlapping (the certified bound's tolerance)


def arm_sweep_pieces(layout: LayoutSpec) -> tuple[np.ndarray, ...]:
    """The arm in its own frame (u along the arm, v up from its top surface): plate, thin plate and stoppers, m."""
    a = layout.data.arm
    half, off = a.plate.length_mm * _MM / 2, a.pivot_offset_mm * _MM
    top = (a.thrower_plate.thickness_mm + a.stoppers.height_mm) * _MM
    return (rectangle(-half + off, half + off, -a.plate.thickness_mm * _MM, top),)


def reach_ratio(layout: LayoutSpec, point) -> float:
    """The smallest release speed of a flight through ``point`` (2,) [m], as a fraction of what the arm can do there."""
    arm, g = arm_model(layout), layout.data.gravity_mps2
    theta = np.linspace(arm.theta_min, arm.theta_max, 721)[:, None, None]
    r = np.linspace(arm.radius_min, arm.radius_max, 21)[None, :, None]
    d = arm.plate_thickness + np.array([0.005, 0.015, 0.03, 0.06])[None, None, :]
    px, py = r * np.cos(theta) - d * np.sin(theta), r * np.sin(theta) + d * np.cos(theta)
    rho = np.hypot(px, py)
    alpha = np.arctan2(py, px) + np.pi / 2  # the release velocity is perpendicular to the arm's radius
    c, s = np.cos(alpha), np.sin(alpha)
    dx, dy = point[0] - px, point[1] - py
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = dx * s / c - dy  # height of the straight line above the point: gravity must bend it down that much
        v2 = g * dx**2 / (2.0 * c**2 * rise)
        v = np.sqrt(np.where((rise > 0) & (dx * c > 0), v2, np.inf))
        t = dx / (v * c)
    ok = np.isfinite(v) & (t > 0) & (t <= 2.0)
    ratio = np.where(ok, v / (arm.theta_dot_max * rho), np.inf)
    return float(ratio.min())


def _overlap(pieces_a, pieces_b) -> float:
    """The signed distance of two unions of convex pieces where they overlap (< 0), else 0.

    Only pieces whose bounding boxes meet are compared: two pallets of 100
    nests are 10^4 pairs of pieces, of which a handful can touch.
    """
    a = [np.asarray(p, float) for p in pieces_a]
    b = [np.asarray(p, float) for p in pieces_b]
    if not a or not b:
        return 0.0
    lo_a, hi_a = np.array([p.min(axis=0) for p in a]), np.array([p.max(axis=0) for p in a])
    lo_b, hi_b = np.array([p.min(axis=0) for p in b]), np.array([p.max(axis=0) for p in b])
    meet = np.all((lo_a[:, None] <= hi_b[None] + 1e-9) & (lo_b[None] <= hi_a[:, None] + 1e-9), axis=2)
    pairs = np.argwhere(meet)
    return min((static_distance([a[i]], [b[j]]) for i, j in pairs), default=0.0)


def check_layout(layout: LayoutSpec) -> None:
    """Raise :class:`CellInputError` with every geometric problem of the layout (nothing if it has none)."""
    data, source, marks = layout.data, str(layout.path), layout.marks
    errors: list[tuple[tuple, str]] = []  # (field path, message)
    elsewhere: list[str] = []  # problems of the files the layout refers to, in their own files

    seen: dict[str, tuple] = {}
    for kind in ("pallets", "fixtures", "obstacles"):
        for i, item in enumerate(getattr(data, kind)):
            here = (kind, i, "name")
            if item.name == "conveyor" and data.conveyor is not None:
                errors.append((here, "'conveyor' names the layout's conveyor: choose another name"))
            elif item.name in seen:
                first = seen[item.name]
                errors.append((here, f"duplicate name {item.name!r} (also {first[0]}[{first[1]}])"))
            else:
                seen[item.name] = (kind, i)

    arm = data.arm
    if data.conveyor is not None:
        cv = data.conveyor
        lo, hi = arm.thrower_plate.radius_min_mm, arm.thrower_plate.radius_max_mm
        if not lo <= cv.radius_mm <= hi:
            errors.append((("conveyor", "radius_mm"), f"must lie in the thin plate's range [{lo:g}, {hi:g}] (got {cv.radius_mm:g})"))
        if not arm.theta_min_deg <= cv.load_angle_deg <= arm.theta_max_deg:
            errors.append((("conveyor", "load_angle_deg"),
                           f"must lie within the joint limits [{arm.theta_min_deg:g}, {arm.theta_max_deg:g}] (got {cv.load_angle_deg:g})"))

    # every body of the cell, with the key to point at
    bodies: list[tuple[tuple, Body]] = []
    for i, p in enumerate(data.pallets):
        pb = pallet_body(p)
        bodies.append((("pallets", i, "pose"), pb.body(0.0)))
    for i, fx in enumerate(data.fixtures):
        path, why = resolve_reference(source, fx.part, "part file")
        if why:
            errors.append((("fixtures", i, "part"), why))
            continue
        try:
            part = load_part(path)
        except CellInputError as e:
            here = ("fixtures", i, "part")
            elsewhere.extend(referred(e.errors, source, marks.at(here), here))
            continue
        bodies.append((("fixtures", i, "pose"), placed_on(part, Pose2(), fx.pose, fx.name).body(0.0)))
    for i, o in enumerate(data.obstacles):
        bodies.append((("obstacles", i, "pose"), Body(o.name, obstacle_pieces(o), 0.0)))
    if data.conveyor is not None:
        bodies.append((("conveyor", "end"), Body("conveyor", conveyor_pieces(data.conveyor), 0.0)))

    # the arm's swept region
    a = arm_model(layout)
    turn = Motion((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), a.theta_min, 1.0, a.theta_max - a.theta_min)
    report = sweep(arm_sweep_pieces(layout), turn, [b for _, b in bodies])
    for (here, body), got in zip(bodies, report.bodies):
        if got.distance < TOUCH:
            angle = np.degrees(a.theta_min + got.time)
            errors.append((here, f"{body.name} lies in the arm's swept region (the arm reaches it at θ = {angle:.0f}°; "
                                 f"keep it clear of the plate, which reaches {_reach(layout):.0f} mm from the pivot)"))

    # bodies overlapping one another
    for i, (here, body) in enumerate(bodies):
        for there, other in bodies[i + 1:]:
            depth = _overlap(body.pieces, other.pieces)
            if depth < -1e-9:  # touching is fine (a part resting on its base)
                errors.append((there, f"{other.name} overlaps {body.name} (by {-depth * 1e3:.1f} mm)"))

    # every nest within reach
    for i, p in enumerate(data.pallets):
        for nest in pallet_body(p).nests:
            ratio = reach_ratio(layout, nest.X_WN.p)
            if ratio > REACH_SLACK:
                x, y = nest.X_WN.p
                need = "no ballistic flight from the arm passes through it" if not np.isfinite(ratio) else \
                    f"the easiest flight through it needs {ratio:.2f} × the arm's top speed"
                errors.append((("pallets", i, "pose"),
                               f"nest {nest.index} of {p.name!r} (mouth at x = {x:.3f} m, y = {y:.3f} m) is out of reach: {need}"))

    if errors or elsewhere:
        found = sorted(((marks.at(here), message(source, marks.at(here), here, what)) for here, what in errors),
                       key=lambda item: item[0])
        raise CellInputError([line for _, line in found] + elsewhere)


def _reach(layout: LayoutSpec) -> float:
    a = layout.data.arm
    return a.plate.length_mm / 2 + abs(a.pivot_offset_mm)

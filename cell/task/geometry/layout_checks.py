"""Rules of a layout that need geometry, and :func:`load_layout`: a layout read, its fixtures' parts loaded, checked.

Each rule (:data:`RULES`) looks at the layout and its bodies and gives
(field path, message) for every problem it finds; :func:`check_layout` runs
them all and reports every problem at once, each at the key it is about:

- **Names.** Pallets, fixtures and obstacles have unique names, and none is
  called ``conveyor`` when the layout has one.
- **The conveyor** sets parts down within the thin plate's range and the
  joint limits.
- **The arm's swept region.** The arm (its main plate, with the thin plate
  and stoppers on top) turning through its whole joint range is swept with
  the same certified clearance check as a flight (:mod:`cell.task.geometry.clearance`):
  no pallet, fixture, obstacle or the conveyor may touch it.
- **Overlaps.** No two bodies overlap (touching is fine: a part resting on its base).
- **Reach.** A nest is out of reach when no throw passes through its mouth's
  centre at all: for every release angle and radius in the arm's range (on a
  fine grid, with the part's CoM 5–60 mm above the thin plate), the release
  speed a ballistic flight through the point needs, against θ̇_max·ρ. This
  ignores φ and ẏ, so it only rejects nests no throw could ever serve;
  whether a given part reaches a given nest is the compiler's question.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from cell.model.bisection import bisect_edge

from ..files.errors import CellInputError, message
from ..files.load import fixture_parts, read_layout
from ..files.marked_yaml import FieldPath
from ..files.nominal import arm_model
from ..files.read import PathLike
from ..files.specs import LayoutSpec
from ..files.units import MM
from .clearance import Body, Motion, static_distance, sweep
from .planar import Pose2, rectangle
from .scene import conveyor_pieces, obstacle_pieces, pallet_body, placed_on

REACH_SLACK = 1.02  # a nest is out of reach when even the best release needs 2 % more speed than the arm has
TOUCH = 5e-5  # m: bodies closer than this count as overlapping (the certified bound's tolerance)


def arm_sweep_pieces(layout: LayoutSpec) -> tuple[np.ndarray, ...]:
    """The arm in its own frame (u along the arm, v up from its top surface): plate, thin plate and stoppers, m."""
    a = layout.data.arm
    half, off = a.plate.length_mm * MM / 2, a.pivot_offset_mm * MM
    top = (a.thrower_plate.thickness_mm + a.stoppers.height_mm) * MM
    return (rectangle(-half + off, half + off, -a.plate.thickness_mm * MM, top),)


def reach_ratio(layout: LayoutSpec, point) -> float:
    """The smallest release speed of a flight through ``point`` (2,) [m], as a fraction of what the arm can do there."""
    arm, g = arm_model(layout), layout.data.gravity_mps2
    px, py, c, s, two_c2, top_speed = _release_grid(arm.theta_min, arm.theta_max, arm.radius_min, arm.radius_max,
                                                    arm.plate_thickness, arm.theta_dot_max)
    dx, dy = point[0] - px, point[1] - py
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = dx * s / c - dy  # height of the straight line above the point: gravity must bend it down that much
        v2 = g * dx**2 / (two_c2 * rise)
        v = np.sqrt(np.where((rise > 0) & (dx * c > 0), v2, np.inf))
        t = dx / (v * c)
    ok = np.isfinite(v) & (t > 0) & (t <= 2.0)
    ratio = np.where(ok, v / top_speed, np.inf)
    return float(ratio.min())


@functools.lru_cache(maxsize=8)
def _release_grid(theta_min: float, theta_max: float, radius_min: float, radius_max: float, plate_thickness: float,
                  theta_dot_max: float) -> tuple[np.ndarray, ...]:
    """The release points of :func:`reach_ratio`'s grid (721 angles × 21 radii × 4 heights of the CoM above the thin
    plate) and what of a flight from them does not depend on its target: px, py [m], cos and sin of the release
    direction, 2·cos², the arm's top speed there θ̇_max·ρ [m/s]. The same for every nest of a layout: made once
    (~half of each nest's check)."""
    theta = np.linspace(theta_min, theta_max, 721)[:, None, None]
    r = np.linspace(radius_min, radius_max, 21)[None, :, None]
    d = plate_thickness + np.array([0.005, 0.015, 0.03, 0.06])[None, None, :]
    px, py = r * np.cos(theta) - d * np.sin(theta), r * np.sin(theta) + d * np.cos(theta)
    rho = np.hypot(px, py)
    alpha = np.arctan2(py, px) + np.pi / 2  # the release velocity is perpendicular to the arm's radius
    c, s = np.cos(alpha), np.sin(alpha)
    grid = (px, py, c, s, 2.0 * c**2, theta_dot_max * rho)
    for a in grid:
        a.flags.writeable = False  # shared by every call
    return grid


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


@dataclass(frozen=True)
class Located:
    """A body of the cell and the key of the layout that a message about it points at."""

    where: FieldPath
    body: Body


Problems = Iterable[tuple[FieldPath, str]]
Rule = Callable[[LayoutSpec, list[Located]], Problems]


def cell_bodies(layout: LayoutSpec) -> list[Located]:
    """Every body of the cell (pallets, the fixtures whose parts loaded, obstacles, the conveyor), at its key."""
    data = layout.data
    out = [Located(("pallets", i, "pose"), pallet_body(p).body(0.0)) for i, p in enumerate(data.pallets)]
    out += [Located(("fixtures", i, "pose"), placed_on(layout.fixture_parts[fx.name], Pose2(), fx.pose, fx.name).body(0.0))
            for i, fx in enumerate(data.fixtures) if fx.name in layout.fixture_parts]
    out += [Located(("obstacles", i, "pose"), Body(o.name, obstacle_pieces(o), 0.0)) for i, o in enumerate(data.obstacles)]
    if data.conveyor is not None:
        out.append(Located(("conveyor", "end"), Body("conveyor", conveyor_pieces(data.conveyor), 0.0)))
    return out


def unique_names(layout: LayoutSpec, bodies: list[Located]) -> Problems:
    data = layout.data
    seen: dict[str, tuple] = {}
    for kind in ("pallets", "fixtures", "obstacles"):
        for i, item in enumerate(getattr(data, kind)):
            here = (kind, i, "name")
            if item.name == "conveyor" and data.conveyor is not None:
                yield here, "'conveyor' names the layout's conveyor: choose another name"
            elif item.name in seen:
                first = seen[item.name]
                yield here, f"duplicate name {item.name!r} (also {first[0]}[{first[1]}])"
            else:
                seen[item.name] = (kind, i)


def conveyor_on_the_arm(layout: LayoutSpec, bodies: list[Located]) -> Problems:
    arm, cv = layout.data.arm, layout.data.conveyor
    if cv is None:
        return
    lo, hi = arm.thrower_plate.radius_min_mm, arm.thrower_plate.radius_max_mm
    if not lo <= cv.radius_mm <= hi:
        yield ("conveyor", "radius_mm"), f"must lie in the thin plate's range [{lo:g}, {hi:g}] (got {cv.radius_mm:g})"
    if not arm.theta_min_deg <= cv.load_angle_deg <= arm.theta_max_deg:
        yield (("conveyor", "load_angle_deg"),
               f"must lie within the joint limits [{arm.theta_min_deg:g}, {arm.theta_max_deg:g}] (got {cv.load_angle_deg:g})")


def clear_of_the_arm(layout: LayoutSpec, bodies: list[Located]) -> Problems:
    """Nothing in the region the arm sweeps through its joint range (the same certified sweep as a flight)."""
    a = arm_model(layout)
    turn = Motion((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), a.theta_min, 1.0, a.theta_max - a.theta_min)
    pieces = arm_sweep_pieces(layout)
    report = sweep(pieces, turn, [b.body for b in bodies])
    for located, got in zip(bodies, report.bodies):
        if got.distance < TOUCH:
            angle = np.degrees(_first_touch(pieces, located.body, a.theta_min, a.theta_min + got.time))
            yield located.where, (f"{located.body.name} lies in the arm's swept region (the arm reaches it at θ = "
                                  f"{angle:.0f}°; keep it clear of the plate, which reaches {_reach(layout):.0f} mm "
                                  f"from the pivot)")


def _first_touch(arm_pieces, body: Body, theta_min: float, theta_deepest: float) -> float:
    """The angle [rad] at which the arm, turning up from ``theta_min``, first touches ``body`` (it is deepest in it at
    ``theta_deepest``): bisected to 0.01°."""
    def touches(theta: float) -> bool:
        return static_distance([Pose2(0.0, 0.0, theta).apply(p) for p in arm_pieces], body.pieces) < TOUCH

    if touches(theta_min):
        return theta_min
    return bisect_edge(touches, theta_min, theta_deepest, tol=np.radians(0.01))[0]


def no_overlaps(layout: LayoutSpec, bodies: list[Located]) -> Problems:
    for i, first in enumerate(bodies):
        for other in bodies[i + 1:]:
            depth = _overlap(first.body.pieces, other.body.pieces)
            if depth < -1e-9:  # touching is fine (a part resting on its base)
                yield other.where, f"{other.body.name} overlaps {first.body.name} (by {-depth * 1e3:.1f} mm)"


def nests_within_reach(layout: LayoutSpec, bodies: list[Located]) -> Problems:
    for i, p in enumerate(layout.data.pallets):
        for nest in pallet_body(p).nests:
            ratio = reach_ratio(layout, nest.X_WN.p)
            if ratio > REACH_SLACK:
                x, y = nest.X_WN.p
                need = "no ballistic flight from the arm passes through it" if not np.isfinite(ratio) else \
                    f"the easiest flight through it needs {ratio:.2f} × the arm's top speed"
                yield (("pallets", i, "pose"),
                       f"nest {nest.index} of {p.name!r} (mouth at x = {x:.3f} m, y = {y:.3f} m) is out of reach: {need}")


RULES: tuple[Rule, ...] = (unique_names, conveyor_on_the_arm, clear_of_the_arm, no_overlaps, nests_within_reach)


def check_layout(layout: LayoutSpec, problems: Problems = (), elsewhere: Iterable[str] = ()) -> None:
    """Raise :class:`CellInputError` with every problem of the layout: ``problems`` already found (field path,
    message), every rule's, and ``elsewhere`` (problems of the files it refers to, in their own files)."""
    bodies = cell_bodies(layout)
    errors = [*problems, *(found for rule in RULES for found in rule(layout, bodies))]
    elsewhere = list(elsewhere)
    if errors or elsewhere:
        marks, source = layout.marks, str(layout.path)
        found = sorted(((marks.at(here), message(source, marks.at(here), here, what)) for here, what in errors),
                       key=lambda item: item[0])
        raise CellInputError([line for _, line in found] + elsewhere)


def load_layout(path: PathLike | None = None) -> LayoutSpec:
    """Load a layout file (None: the default): read it, load its fixtures' parts, check its geometry.

    Raises
    ------
    CellInputError — every problem of the layout and of the part files it refers to, at once.
    """
    spec = read_layout(path)
    parts, problems, elsewhere = fixture_parts(spec)
    spec = dataclasses.replace(spec, fixture_parts=MappingProxyType(parts))
    check_layout(spec, problems, elsewhere)
    return spec


def _reach(layout: LayoutSpec) -> float:
    a = layout.data.arm
    return a.plate.length_mm / 2 + abs(a.pivot_offset_mm)

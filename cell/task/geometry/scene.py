"""The cell as geometry in the throwing plane: pallets and their nests, fixtures, obstacles, the conveyor.

Built once from a loaded layout (:func:`build_scene`), in metres and radians, without reading a
file (the layout carries its fixtures' parts).
Frames (monogram notation, :mod:`cell.task.geometry.planar`): ``X_WP`` a pallet in the
world plane W (origin at the centre of its mouth line, y out of the mouths),
``X_PN`` a nest in its pallet (at the nest's mouth centre), ``X_WN = X_WP @
X_PN``. A part placed in the cell (a fixture, or a part at its goal) has a
planar frame ``X_WF`` and sits in it with rotation ``R_FP`` (its part frame
P in F), so ``R_WP = rot_z(X_WF.angle) @ R_FP``.

:meth:`Scene.bodies` gives what a flight must clear: every body with the
job's margin, except the throw's target — a nest counts without margin
inside its mouth (its pocket, and what of the pallet lies within the
margin of the pocket), a mating target counts without margin as a whole.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..files.axes import axes_rotation
from ..files.specs import LayoutSpec, PartSpec
from ..files.units import MM
from .clearance import Body
from .planar import Pose2, bounds, plane_angle, project, rectangle, rot_z
from .shapes import part_pieces

Rect = tuple[float, float, float, float]  # (x0, x1, y0, y1) in a planar frame, m


@dataclass(frozen=True)
class Nest:
    """One nest: its frame X_WN (origin at the mouth's centre, y out of the mouth), pocket and held orientation."""

    pallet: str
    index: int
    X_WN: Pose2
    width: float  # m, across the mouth
    depth: float  # m
    R_NP: np.ndarray = field(repr=False)  # the held part's rotation in the nest frame (before angle)
    angle: float  # rad, the held part turned in the nest
    catch: float  # m, the held part above the floor at the goal

    @property
    def name(self) -> str:
        return f"{self.pallet}[{self.index}]"


@dataclass(frozen=True)
class PalletBody:
    """A pallet: its frame X_WP, its solid as rectangles in that frame, its nests."""

    name: str
    X_WP: Pose2
    rects: tuple[Rect, ...]
    cavities: tuple[Rect, ...]  # each nest's pocket, in the pallet frame
    nests: tuple[Nest, ...]
    ledges: tuple[Rect | None, ...] = ()  # each nest's ledge (also in rects), in the pallet frame

    def body(self, margin: float) -> Body:
        return Body(self.name, tuple(self.X_WP.apply(rectangle(*r)) for r in self.rects), margin)

    def split(self, index: int, margin: float) -> tuple[Body | None, Body]:
        """The pallet as the target of nest ``index``: (the rest, with the margin; the pocket's liner, without).

        The liner is what of the pallet lies within ``margin`` of the nest's
        pocket (measured along the pallet's axes): inside its mouth a part
        must only not touch it.
        """
        x0, x1, y0, y1 = self.cavities[index]
        zone = (x0 - margin, x1 + margin, y0 - margin, y1 + margin)
        liner, rest = [], []
        own = self.ledges[index] if self.ledges else None
        for r in self.rects:
            if r == own:  # the nest's ledge catches its part: no contact is all a throw into it needs
                liner.append(r)
                continue
            inside = _intersect(r, zone)
            if inside is not None:
                liner.append(inside)
            rest.extend(_subtract(r, zone))
        world = self.X_WP.apply
        nest = self.nests[index]
        pocket = Body(f"{nest.name} pocket", tuple(world(rectangle(*r)) for r in liner), 0.0, "pocket")
        others = Body(self.name, tuple(world(rectangle(*r)) for r in rest), margin, "target") if rest else None
        return others, pocket


@dataclass(frozen=True)
class Placed:
    """A part placed in the cell: planar frame X_WF, rotation R_FP, its outline in the plane."""

    name: str
    part: PartSpec = field(repr=False)
    X_WF: Pose2
    R_FP: np.ndarray = field(repr=False)

    @property
    def R_WP(self) -> np.ndarray:
        """(3, 3) the part frame in the plane's x, y, z."""
        return rot_z(self.X_WF.angle) @ self.R_FP

    @property
    def pieces(self) -> tuple[np.ndarray, ...]:
        """The part's convex pieces in the plane, (k, 2) m each."""
        return project(part_pieces(self.part), self.R_WP, Pose2(self.X_WF.x, self.X_WF.y, 0.0))

    @property
    def com(self) -> np.ndarray:
        """(2,) the CoM in the plane [m]."""
        com_P = np.asarray(self.part.mesh.center_mass, float)
        return self.X_WF.p + (self.R_WP @ com_P)[:2]

    def body(self, required: float, kind: str = "obstacle") -> Body:
        return Body(self.name, self.pieces, required, kind)


@dataclass(frozen=True)
class Scene:
    """The static cell: pallets, fixtures, obstacles and the conveyor, in the plane."""

    name: str
    pallets: tuple[PalletBody, ...]
    fixtures: tuple[Placed, ...]
    obstacles: tuple[tuple[str, tuple[np.ndarray, ...]], ...]

    def fixture(self, name: str) -> Placed:
        return next(f for f in self.fixtures if f.name == name)

    @property
    def nests(self) -> tuple[Nest, ...]:
        return tuple(n for p in self.pallets for n in p.nests)

    def bodies(self, margin: float, target: Nest | Placed | None = None, placed=()) -> tuple[Body, ...]:
        """Everything a flight to ``target`` must clear, with the clearance each requires.

        Parameters
        ----------
        margin : m — the safety margin from every body but the target.
        target : the nest the part is thrown into (its pallet split, see
            :meth:`PalletBody.split`), or the placed part / fixture it mates with
            (no margin), or None.
        placed : parts already placed in the cell (obstacles like any other).
        """
        out: list[Body] = []
        for pallet in self.pallets:
            if isinstance(target, Nest) and target.pallet == pallet.name:
                rest, pocket = pallet.split(target.index, margin)
                out.extend(b for b in (rest, pocket) if b is not None)
            else:
                out.append(pallet.body(margin))
        for other in (*self.fixtures, *placed):
            if target is not None and isinstance(target, Placed) and other.name == target.name:
                out.append(other.body(0.0, "mate"))
            else:
                out.append(other.body(margin))
        out.extend(Body(name, pieces, margin) for name, pieces in self.obstacles)
        return tuple(out)


# --------------------------------------------------------------------------- placing parts


def held_in(part: PartSpec, nest: Nest, name: str) -> Placed:
    """The part as the nest holds it at the goal: centred across the mouth, ``catch`` above the pocket floor."""
    turned = Pose2(0.0, 0.0, nest.angle)
    x0, x1, y0, _ = bounds(project(part_pieces(part), rot_z(nest.angle) @ nest.R_NP))
    X_NF = Pose2(-(x0 + x1) / 2, -nest.depth + nest.catch - y0, 0.0) @ turned
    return Placed(name, part, nest.X_WN @ X_NF, nest.R_NP)


def held_extent(part: PartSpec, nest: Nest) -> tuple[float, float]:
    """(width across the mouth, height above the floor) of the part as the nest holds it [m]."""
    x0, x1, y0, y1 = bounds(project(part_pieces(part), rot_z(nest.angle) @ nest.R_NP))
    return x1 - x0, y1 - y0


def placed_on(part: PartSpec, X_WT: Pose2, placement, name: str) -> Placed:
    """The part placed in the planar frame X_WT by a :class:`~cell.task.files.schema_cell.Placement`."""
    X_TF = Pose2(placement.x_mm * MM, placement.y_mm * MM, float(np.radians(placement.angle_deg)))
    return Placed(name, part, X_WT @ X_TF, axes_rotation(placement.down, placement.along))


# --------------------------------------------------------------------------- building


def pallet_body(spec) -> PalletBody:
    """A :class:`~cell.task.files.schema_cell.Pallet` as geometry (m, rad)."""
    n = spec.nests
    w, depth = n.pocket.width_mm * MM, n.pocket.depth_mm * MM
    pitch = (n.pitch_mm or 0.0) * MM
    wall, floor = spec.wall_mm * MM, spec.floor_mm * MM
    centres = [(k - (n.count - 1) / 2) * pitch for k in range(n.count)]
    left, right = centres[0] - w / 2 - wall, centres[-1] + w / 2 + wall
    rects: list[Rect] = [(left, right, -depth - floor, -depth), (left, centres[0] - w / 2, -depth, 0.0)]
    rects += [(centres[k] + w / 2, centres[k + 1] - w / 2, -depth, 0.0) for k in range(n.count - 1)]
    rects.append((centres[-1] + w / 2, right, -depth, 0.0))
    X_WP = Pose2(spec.pose.x_mm * MM, spec.pose.y_mm * MM, float(np.radians(spec.pose.angle_deg)))
    R_NP = axes_rotation(n.holds.down, n.holds.along)
    nests = tuple(
        Nest(spec.name, k, X_WP @ Pose2(c, 0.0, 0.0), w, depth, R_NP, float(np.radians(n.holds.angle_deg)), n.catch_mm * MM)
        for k, c in enumerate(centres)
    )
    cavities = tuple((c - w / 2, c + w / 2, -depth, 0.0) for c in centres)
    ledges: list[Rect | None] = [None] * n.count
    if n.ledge is not None:
        s = 1.0 if n.ledge.side == "+x" else -1.0
        for k, c in enumerate(centres):
            end = k == (n.count - 1 if s > 0 else 0)
            beside = wall if end else pitch - w  # the wall between this pocket and the next on that side
            face, outer = c + s * n.ledge.face_mm * MM, c + s * (w / 2 + beside)
            ledges[k] = (min(face, outer), max(face, outer), -depth, n.ledge.length_mm * MM)  # from the floor out
        rects += [r for r in ledges if r is not None]
    return PalletBody(spec.name, X_WP, tuple(rects), cavities, nests, tuple(ledges))


def obstacle_pieces(spec) -> tuple[np.ndarray, ...]:
    """An :class:`~cell.task.files.schema_cell.Obstacle` as one rectangle in the plane."""
    a, b = spec.size_mm[0] * MM / 2, spec.size_mm[1] * MM / 2
    X = Pose2(spec.pose.x_mm * MM, spec.pose.y_mm * MM, float(np.radians(spec.pose.angle_deg)))
    return (X.apply(rectangle(-a, a, -b, b)),)


def conveyor_pieces(spec) -> tuple[np.ndarray, ...]:
    """The belt: a rectangle from its discharge end, running along its angle, top surface at the end's height."""
    X = Pose2(spec.end.x_mm * MM, spec.end.y_mm * MM, float(np.radians(spec.end.angle_deg)))
    return (X.apply(rectangle(0.0, spec.length_mm * MM, -spec.thickness_mm * MM, 0.0)),)


def build_scene(layout: LayoutSpec) -> Scene:
    """The layout's cell in the plane (a loaded layout: its fixtures' parts are read with it)."""
    data = layout.data
    fixtures = []
    for fx in data.fixtures:
        if fx.name not in layout.fixture_parts:
            raise ValueError(f"fixture {fx.name!r}: its part is not loaded (load the layout with load_layout)")
        fixtures.append(placed_on(layout.fixture_parts[fx.name], Pose2(), fx.pose, fx.name))
    obstacles = [(o.name, obstacle_pieces(o)) for o in data.obstacles]
    if data.conveyor is not None:
        obstacles.append(("conveyor", conveyor_pieces(data.conveyor)))
    return Scene(data.name, tuple(pallet_body(p) for p in data.pallets), tuple(fixtures), tuple(obstacles))


def _intersect(r: Rect, c: Rect) -> Rect | None:
    x0, x1, y0, y1 = max(r[0], c[0]), min(r[1], c[1]), max(r[2], c[2]), min(r[3], c[3])
    return (x0, x1, y0, y1) if x1 - x0 > 1e-12 and y1 - y0 > 1e-12 else None


def _subtract(r: Rect, c: Rect) -> list[Rect]:
    """r minus c as up to four rectangles."""
    if _intersect(r, c) is None:
        return [r]
    out = []
    x0, x1, y0, y1 = r
    if c[0] > x0:
        out.append((x0, c[0], y0, y1))
    if c[1] < x1:
        out.append((c[1], x1, y0, y1))
    xa, xb = max(x0, c[0]), min(x1, c[1])
    if c[2] > y0:
        out.append((xa, xb, y0, c[2]))
    if c[3] < y1:
        out.append((xa, xb, c[3], y1))
    return [q for q in out if q[1] - q[0] > 1e-12 and q[3] - q[2] > 1e-12]


def goal_pose(placed: Placed, R_AP: np.ndarray) -> tuple[float, float, float] | None:
    """The goal (x [m], y [m], φ [rad]) of the CoM of a part arriving with resting pose R_AP at ``placed``.

    φ is the angle of the part's u–v frame (its resting frame on the arm):
    R_WP = rot_z(φ) R_AP. None when no φ does it — the placed part shows the
    other face to the viewer, and a planar throw cannot turn it over.
    """
    phi = plane_angle(placed.R_WP @ np.asarray(R_AP, float).T, tol=1e-6)
    if phi is None:
        return None
    x, y = placed.com
    return float(x), float(y), phi

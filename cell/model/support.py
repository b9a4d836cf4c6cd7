"""How a part rests on a plane: its support polygon, whether a face points down, its static stability margin.

A rigid part on a flat plate touches it with its convex hull: the support is
the hull's lowest vertices (within :data:`~.tolerances.TOL`'s resting-face
tolerance), their convex hull in the plane the *support polygon*. It is a
face only if that polygon has an area; a single vertex (a pyramid on its apex)
or a segment (a cylinder on its side, a hexagonal prism on a corner) is no
face, and the nominal model — whose vertices A and B are the ends of the
resting face along the arm and which assumes the part cannot turn out of the
throwing plane — does not hold for it. The static stability margin is the
distance from the centre of mass's projection to the nearest edge of the
polygon (negative outside: the part tips over), its tip angle
atan(margin / height) the tilt that would topple it.

:func:`stable_poses` lists every face of the hull a part can rest on, for
messages that say what a mesh offers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .tolerances import TOL

if TYPE_CHECKING:
    import trimesh


@dataclass(frozen=True)
class Support:
    """The part's contact with the plane in one orientation, in the plane's (u, w) about the CoM [m].

    Attributes
    ----------
    kind : ``face``, ``edge`` or ``vertex``.
    polygon : (k, 2) float — the support polygon's corners, counter-clockwise (1 or 2 points for a vertex or edge).
    height : m — the CoM above the plane.
    margin : m — the CoM's projection from the polygon's nearest edge (< 0 outside; 0 for a vertex or edge).
    """

    kind: str
    polygon: np.ndarray
    height: float
    margin: float
    u_range: tuple[float, float] = (0.0, 0.0)  # m: the lowest vertices' extent along u (−l_B, l_A)

    @property
    def tip_angle(self) -> float:
        """rad — the tilt that topples the part (its static stability margin as an angle)."""
        return float(np.arctan2(self.margin, self.height))

    def no_face_reason(self) -> str | None:
        """Why the part does not rest on a face (None if it does)."""
        if self.kind == "vertex":
            return "no face points down: it would stand on a vertex (point support)"
        if self.kind == "edge":
            (u0, w0), (u1, w1) = self.polygon
            if abs(u1 - u0) <= TOL.resting_face_m:
                lie = "across the arm (no vertices A and B)"
            elif abs(w1 - w0) <= TOL.resting_face_m:
                lie = "along the arm (it would roll out of the throwing plane)"
            else:
                lie = "slanted across the arm"
            return f"no face points down: it would rest on an edge, a line contact {lie}"
        return None


def support(points: np.ndarray) -> Support:
    """The support of a part whose hull vertices, about its CoM in the arm frame (u, v, w), are ``points`` (n, 3) [m]."""
    points = np.asarray(points, float)
    v_min = points[:, 1].min()
    low = points[points[:, 1] <= v_min + TOL.resting_face_m][:, [0, 2]]
    polygon = _hull_2d(low)
    height = float(-v_min)
    u_range = (float(low[:, 0].min()), float(low[:, 0].max()))
    if len(polygon) == 1 or np.ptp(low, axis=0).max() <= TOL.resting_face_m:
        return Support("vertex", polygon[:1], height, 0.0, u_range)
    if len(polygon) == 2 or _area(polygon) <= TOL.resting_face_m * _perimeter(polygon):
        ends = polygon[[np.argmin(polygon @ _dir(polygon)), np.argmax(polygon @ _dir(polygon))]]
        return Support("edge", ends, height, 0.0, u_range)
    return Support("face", polygon, height, _margin(polygon, np.zeros(2)), u_range)


@dataclass(frozen=True)
class StablePose:
    """A face of the part's hull it can rest on.

    Attributes
    ----------
    normal : (3,) float — the face's outward normal in the part frame P (the direction that points down).
    polygon : (k, 3) float, m — the support polygon's corners in P.
    height : m — the CoM above the face.
    margin : m — static stability margin (> 0).
    """

    normal: np.ndarray
    polygon: np.ndarray
    height: float
    margin: float

    @property
    def tip_angle(self) -> float:
        return float(np.arctan2(self.margin, self.height))

    def down(self) -> str:
        """The normal as a part file writes it: an axis name when it is one, else a vector."""
        for name, axis in (("+x", (1, 0, 0)), ("-x", (-1, 0, 0)), ("+y", (0, 1, 0)), ("-y", (0, -1, 0)),
                           ("+z", (0, 0, 1)), ("-z", (0, 0, -1))):
            if np.allclose(self.normal, axis, atol=1e-9):
                return name
        return "[" + ", ".join(f"{c:.4g}" for c in self.normal + 0.0) + "]"

    def describe(self) -> str:
        return f"down {self.down()} (margin {self.margin * 1e3:.1f} mm, tips at {np.degrees(self.tip_angle):.0f}°)"


def stable_poses(mesh: trimesh.Trimesh, com: np.ndarray | None = None) -> tuple[StablePose, ...]:
    """Every hull face the part rests on with its CoM strictly inside, most stable first (largest tip angle)."""
    hull = mesh.convex_hull
    com = np.asarray(mesh.center_mass if com is None else com, float)
    normals = np.asarray(hull.face_normals, float)
    vertices = np.asarray(hull.vertices, float)
    groups = [list(f) for f in hull.facets]
    grouped = set(i for g in groups for i in g)
    groups += [[i] for i in range(len(hull.faces)) if i not in grouped]
    poses = []
    for g in groups:
        n = normals[g[0]]
        n = n / np.linalg.norm(n)
        offset = vertices @ n
        on = vertices[offset >= offset.max() - TOL.resting_face_m]
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        rel = on - com
        polygon = _hull_2d(np.column_stack([rel @ e1, rel @ e2]))
        if len(polygon) < 3:
            continue
        margin = _margin(polygon, np.zeros(2))
        if margin <= TOL.resting_face_m:
            continue
        corners = com + polygon[:, :1] * e1 + polygon[:, 1:] * e2
        poses.append(StablePose(n, corners, float(offset.max() - com @ n), margin))
    return tuple(sorted(poses, key=lambda p: -p.tip_angle))


def offered(poses: tuple[StablePose, ...], limit: int = 6) -> str:
    """The poses a mesh offers, for a message: ``down -z (margin 15.0 mm, tips at 45°), …``."""
    if not poses:
        return "the mesh offers no face to rest on"
    shown = ", ".join(p.describe() for p in poses[:limit])
    more = f" and {len(poses) - limit} more" if len(poses) > limit else ""
    return f"the mesh rests on {shown}{more}"


def _hull_2d(points: np.ndarray) -> np.ndarray:
    """Convex hull (monotone chain), counter-clockwise, of (n, 2) points; duplicates merged."""
    # sorted(set(...)) rather than np.unique(axis=0), which imports numpy.ma (~15 ms of a `cell validate`)
    pts = sorted(set(map(tuple, np.asarray(points, float).tolist())))
    if len(pts) <= 2:
        return np.array(pts, float).reshape(-1, 2)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], float)


def _area(polygon: np.ndarray) -> float:
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _perimeter(polygon: np.ndarray) -> float:
    return float(np.linalg.norm(np.roll(polygon, -1, axis=0) - polygon, axis=1).sum())


def _dir(polygon: np.ndarray) -> np.ndarray:
    d = polygon.max(axis=0) - polygon.min(axis=0)
    return d / np.linalg.norm(d)


def _margin(polygon: np.ndarray, point: np.ndarray) -> float:
    """Signed distance of ``point`` from the CCW polygon's boundary: > 0 inside."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    edge = b - a
    normal = np.column_stack([edge[:, 1], -edge[:, 0]]) / np.linalg.norm(edge, axis=1, keepdims=True)  # outward
    return float(-np.max(np.einsum("ij,ij->i", point - a, normal)))

"""Generated part shapes — box, H, T — as watertight meshes and as convex pieces.

The mesh (trimesh) is what mass properties, the resting geometry and the
plant use; the convex pieces are what the flight clearance check sweeps: a
box is one piece, an H three, a T two, and a part loaded from a mesh file
its convex hull (which contains the part, so its clearances are never larger
than the true ones). Everything here is in the part frame P, in metres.

The H and T outlines lie in the part's x–z plane and are extruded along y,
centred on the bounding box (see :mod:`cell.task.files.schema_shapes`).
"""

from __future__ import annotations

import numpy as np
import trimesh

from ..files.schema import Shape
from ..files.schema_shapes import HShape, TShape

_MM = 1e-3  # m per mm

Rect = tuple[float, float, float, float]  # (x0, x1, z0, z1), mm


def letter_rectangles(letter: HShape | TShape) -> tuple[Rect, ...]:
    """The letter as axis-aligned rectangles (x0, x1, z0, z1) [mm] that tile it without overlap."""
    if isinstance(letter, HShape):
        w, h, leg, bar = letter.width_mm / 2, letter.height_mm / 2, letter.leg_mm, letter.bar_mm / 2
        return ((-w, -w + leg, -h, h), (-w + leg, w - leg, -bar, bar), (w - leg, w, -h, h))
    w, h, s = letter.width_mm / 2, letter.height_mm / 2, letter.stem_mm / 2
    return ((-w, w, h - letter.bar_mm, h), (-s, s, -h, h - letter.bar_mm))


def letter_outline(letter: HShape | TShape) -> np.ndarray:
    """(n, 2) outline of the letter in (x, z) [mm], counter-clockwise, no repeated point."""
    if isinstance(letter, HShape):
        w, h, bar = letter.width_mm / 2, letter.height_mm / 2, letter.bar_mm / 2
        i = w - letter.leg_mm
        pts = [(-w, -h), (-i, -h), (-i, -bar), (i, -bar), (i, -h), (w, -h),
               (w, h), (i, h), (i, bar), (-i, bar), (-i, h), (-w, h)]
    else:
        w, h, s = letter.width_mm / 2, letter.height_mm / 2, letter.stem_mm / 2
        z = h - letter.bar_mm
        pts = [(-s, -h), (s, -h), (s, z), (w, z), (w, h), (-w, h), (-w, z), (-s, z)]
    return np.array(pts, float)


def triangulate(polygon: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear-clipping triangulation of a simple counter-clockwise polygon (n, 2); triangles are CCW index triples."""
    idx = list(range(len(polygon)))
    tris: list[tuple[int, int, int]] = []

    def cross(o, a, b) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    guard = 0
    while len(idx) > 3:
        guard += 1
        if guard > 10 * len(polygon) ** 2:
            raise ValueError("polygon is not simple")
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = polygon[i0], polygon[i1], polygon[i2]
            if cross(a, b, c) <= 1e-12:
                continue  # reflex or degenerate corner
            inside = any(
                cross(a, b, polygon[j]) >= 0 and cross(b, c, polygon[j]) >= 0 and cross(c, a, polygon[j]) >= 0
                for j in idx if j not in (i0, i1, i2)
            )
            if not inside:
                tris.append((i0, i1, i2))
                del idx[k]
                break
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def extrude(outline_xz: np.ndarray, thickness: float) -> trimesh.Trimesh:
    """A closed prism: the CCW (x, z) outline [m] extruded along y over [−thickness/2, thickness/2]."""
    n = len(outline_xz)
    half = thickness / 2
    front = np.column_stack([outline_xz[:, 0], np.full(n, -half), outline_xz[:, 1]])  # y = −t/2
    back = front + np.array([0.0, thickness, 0.0])  # y = +t/2
    vertices = np.vstack([front, back])
    faces = []
    for a, b, c in triangulate(outline_xz):
        # CCW in (x, z) has its normal along x × z = −y: right for the y = −t/2 cap, reversed for y = +t/2.
        faces.append((a, b, c))
        faces.append((n + a, n + c, n + b))
    for i in range(n):
        j = (i + 1) % n
        # the outline runs CCW in (x, z): its outward side is to the right of each edge
        faces.append((i, n + i, n + j))
        faces.append((i, n + j, j))
    mesh = trimesh.Trimesh(vertices=vertices, faces=np.array(faces), process=True)
    if not mesh.is_volume:  # a bug, not bad input: the outline comes from a validated shape
        raise RuntimeError("extruded outline is not a closed volume")
    return mesh


def shape_mesh(shape: Shape) -> trimesh.Trimesh:
    """The watertight mesh of a generated shape [m], in the part frame P."""
    if shape.box_mm is not None:
        return trimesh.creation.box(extents=np.asarray(shape.box_mm) * _MM)
    letter = shape.h if shape.h is not None else shape.t
    assert letter is not None  # the schema demands exactly one kind
    return extrude(letter_outline(letter) * _MM, letter.thickness_mm * _MM)


def _box_corners(x0, x1, y0, y1, z0, z1) -> np.ndarray:
    return np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)], float)


def shape_pieces(shape: Shape) -> tuple[np.ndarray, ...]:
    """Convex pieces of a generated shape: each (8, 3) box corners [m] in the part frame P."""
    if shape.box_mm is not None:
        a, b, c = np.asarray(shape.box_mm) * _MM / 2
        return (_box_corners(-a, a, -b, b, -c, c),)
    letter = shape.h if shape.h is not None else shape.t
    assert letter is not None
    half = letter.thickness_mm * _MM / 2
    return tuple(_box_corners(x0 * _MM, x1 * _MM, -half, half, z0 * _MM, z1 * _MM)
                 for x0, x1, z0, z1 in letter_rectangles(letter))


def part_pieces(part) -> tuple[np.ndarray, ...]:
    """Convex pieces (n, 3) [m] of a loaded part (:class:`cell.task.files.load.PartSpec`), in its part frame P.

    Generated shapes give their exact pieces; a mesh file gives its convex hull.
    """
    if part.data.shape is not None:
        return shape_pieces(part.data.shape)
    return (np.asarray(part.mesh.convex_hull.vertices, float).copy(),)

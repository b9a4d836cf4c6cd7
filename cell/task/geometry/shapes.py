"""A part as convex pieces: what the flight clearance check sweeps.

A box is one piece, an H three, a T two, and a part loaded from a mesh file
its convex hull (which contains the part, so its clearances are never larger
than the true ones). Everything here is in the part frame P, in metres. The
part's mesh itself (for mass properties, the resting geometry and the plant)
is :mod:`cell.task.files.mesh`.
"""

from __future__ import annotations

import numpy as np

from ..files.schema import Shape
from ..files.schema_shapes import HShape, TShape
from ..files.units import MM

Rect = tuple[float, float, float, float]  # (x0, x1, z0, z1), mm


def letter_rectangles(letter: HShape | TShape) -> tuple[Rect, ...]:
    """The letter as axis-aligned rectangles (x0, x1, z0, z1) [mm] that tile it without overlap."""
    if isinstance(letter, HShape):
        w, h, leg, bar = letter.width_mm / 2, letter.height_mm / 2, letter.leg_mm, letter.bar_mm / 2
        return ((-w, -w + leg, -h, h), (-w + leg, w - leg, -bar, bar), (w - leg, w, -h, h))
    w, h, s = letter.width_mm / 2, letter.height_mm / 2, letter.stem_mm / 2
    return ((-w, w, h - letter.bar_mm, h), (-s, s, -h, h - letter.bar_mm))


def _box_corners(x0, x1, y0, y1, z0, z1) -> np.ndarray:
    return np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)], float)


def shape_pieces(shape: Shape) -> tuple[np.ndarray, ...]:
    """Convex pieces of a generated shape: each (8, 3) box corners [m] in the part frame P."""
    if shape.box_mm is not None:
        a, b, c = np.asarray(shape.box_mm) * MM / 2
        return (_box_corners(-a, a, -b, b, -c, c),)
    letter = shape.h if shape.h is not None else shape.t
    assert letter is not None
    half = letter.thickness_mm * MM / 2
    return tuple(_box_corners(x0 * MM, x1 * MM, -half, half, z0 * MM, z1 * MM)
                 for x0, x1, z0, z1 in letter_rectangles(letter))


def part_pieces(part) -> tuple[np.ndarray, ...]:
    """Convex pieces (n, 3) [m] of a loaded part (:class:`~cell.task.files.load.PartSpec`), in its part frame P.

    Generated shapes give their exact pieces; a mesh file gives its convex hull.
    """
    if part.data.shape is not None:
        return shape_pieces(part.data.shape)
    return (np.asarray(part.mesh.convex_hull.vertices, float).copy(),)

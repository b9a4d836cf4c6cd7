"""A part as convex pieces: what the flight clearance check sweeps.

A loaded part's pieces are :attr:`PartSpec.pieces <cell.task.files.specs.PartSpec>`
(:mod:`cell.task.files.pieces`: a convex mesh its hull, a rectilinear one an
exact union of boxes — a box one, an H three, a T two — any other a CoACD
decomposition that contains the mesh): the very pieces the plant builds its
collision shapes from, so the compiler and the plant never disagree about the
part's shape. Their outlines in the throwing plane
(:func:`~cell.task.geometry.planar.project`) are the pieces' shadows along the
plane's normal — every body of a planar cell spans its depth, so the shadow,
not one section, is what a flight must clear. Everything here is in the part
frame P, in metres. :func:`shape_pieces` gives a generated shape's
rectangles without a mesh.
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
    """Convex pieces (n, 3) [m] of a loaded part (:class:`~cell.task.files.specs.PartSpec`), in its part frame P."""
    if part.pieces is not None:
        return part.pieces.vertices
    if part.data.shape is not None:
        return shape_pieces(part.data.shape)
    return (np.asarray(part.mesh.convex_hull.vertices, float).copy(),)

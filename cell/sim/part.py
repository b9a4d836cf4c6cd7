"""How the plant represents a part: collision shapes from its mesh, and the camera's markers.

A moving concave mesh collides in PyBullet as its convex hull, so a concave
part (the H and T of the paper) must be a union of convex pieces. Parts with
axis-aligned faces are decomposed exactly into boxes (:func:`box_union`);
other convex parts use their hull; other concave parts are refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .spec import PartBody

_AXIS_TOL = 1e-9  # a face normal within this of an axis is axis-aligned
_COORD_TOL = 1e-9  # m: vertex coordinates closer than this are the same grid line


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the part frame P: ``center`` (3,) and ``half_extents`` (3,), m."""

    center: np.ndarray
    half_extents: np.ndarray


def winding_number(points, vertices, faces) -> np.ndarray:
    """(m,) generalised winding number of a closed mesh at ``points`` (m, 3): 1 inside, 0 outside.

    Sum of the solid angles of the triangles seen from each point over 4π
    (Van Oosterom & Strackee), so no ray casting library is needed.
    """
    points = np.atleast_2d(np.asarray(points, float))
    tri = np.asarray(vertices, float)[np.asarray(faces)]  # (f, 3, 3)
    a = tri[None, :, 0, :] - points[:, None, :]
    b = tri[None, :, 1, :] - points[:, None, :]
    c = tri[None, :, 2, :] - points[:, None, :]
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
    numerator = np.einsum("mfi,mfi->mf", a, np.cross(b, c))
    denominator = (
        la * lb * lc
        + np.einsum("mfi,mfi->mf", a, b) * lc
        + np.einsum("mfi,mfi->mf", b, c) * la
        + np.einsum("mfi,mfi->mf", c, a) * lb
    )
    return (2.0 * np.arctan2(numerator, denominator)).sum(axis=1) / (4.0 * np.pi)


def _grid_lines(values) -> np.ndarray:
    values = np.sort(np.asarray(values, float))
    keep = np.concatenate([[True], np.diff(values) > _COORD_TOL])
    return values[keep]


def box_union(vertices, faces) -> list[Box] | None:
    """The mesh as a union of disjoint axis-aligned boxes, or None if it has a slanted face.

    The vertices' coordinates cut space into a grid; the cells inside the mesh
    (by winding number at their centres) are merged greedily along x, then y,
    then z. Exact for any rectilinear solid (box, H, T, L ...).
    """
    vertices = np.asarray(vertices, float)
    faces = np.asarray(faces)
    tri = vertices[faces]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    if np.any(np.abs(np.abs(normals).max(axis=1) - 1.0) > _AXIS_TOL):
        return None
    lines = [_grid_lines(vertices[:, k]) for k in range(3)]
    centers = [0.5 * (g[1:] + g[:-1]) for g in lines]
    X, Y, Z = np.meshgrid(*centers, indexing="ij")
    cells = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    inside = (winding_number(cells, vertices, faces) > 0.5).reshape(X.shape)
    free = inside.copy()
    boxes = []
    nx, ny, nz = inside.shape
    for i, j, k in zip(*np.nonzero(inside)):
        if not free[i, j, k]:
            continue
        i1 = i + 1
        while i1 < nx and free[i1, j, k]:
            i1 += 1
        j1 = j + 1
        while j1 < ny and free[i:i1, j1, k].all():
            j1 += 1
        k1 = k + 1
        while k1 < nz and free[i:i1, j:j1, k1].all():
            k1 += 1
        free[i:i1, j:j1, k:k1] = False
        lo = np.array([lines[0][i], lines[1][j], lines[2][k]])
        hi = np.array([lines[0][i1], lines[1][j1], lines[2][k1]])
        boxes.append(Box(center=0.5 * (lo + hi), half_extents=0.5 * (hi - lo)))
    return boxes


def collision_pieces(part: PartBody) -> tuple[str, list]:
    """The plant's collision representation of a part, in P.

    Returns ``("boxes", [Box, ...])`` for rectilinear parts and ``("hull", [(n, 3)
    vertices])`` for other convex parts. Raises ValueError for a concave part
    with slanted faces (it would collide as its hull).
    """
    boxes = box_union(part.vertices, part.faces)
    if boxes:
        return "boxes", boxes
    from scipy.spatial import ConvexHull

    hull = ConvexHull(part.vertices)
    volume = _mesh_volume(part.vertices, part.faces)
    if abs(hull.volume - volume) > 1e-6 * hull.volume:
        raise ValueError(
            f"part {part.name!r} is concave with slanted faces: the plant can only build concave parts "
            "from axis-aligned boxes (a concave mesh would collide as its convex hull)"
        )
    return "hull", [part.vertices[hull.vertices]]


def _mesh_volume(vertices, faces) -> float:
    tri = np.asarray(vertices, float)[np.asarray(faces)]
    return float(np.einsum("fi,fi->f", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)


def marker_positions(part: PartBody) -> np.ndarray:
    """(k, 3) markers in P [m]: the part file's, or the hull corners of the face seen by the camera.

    The camera looks at the throwing plane from world −y, i.e. along −w of the
    arm frame: the default markers are the corners of the part with the largest
    w in its resting pose (the face nearest the camera).
    """
    if part.markers is not None:
        return np.asarray(part.markers, float)
    from scipy.spatial import ConvexHull

    hull = part.vertices[ConvexHull(part.vertices).vertices]
    w = (part.R_AP @ (hull - part.com).T)[2]
    front = hull[w >= w.max() - 1e-6]
    # a stable order: by angle about the face's centre in the (u, v) plane
    uv = (part.R_AP @ (front - part.com).T)[:2].T
    order = np.argsort(np.arctan2(*(uv - uv.mean(axis=0)).T[::-1]))
    return front[order]


def markers_uv(part: PartBody) -> np.ndarray:
    """(k, 2) marker coordinates [m] in the part's u–v frame, relative to its centre of mass."""
    return (part.R_AP @ (marker_positions(part) - part.com).T)[:2].T

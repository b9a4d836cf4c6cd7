"""Rectilinear meshes as exact unions of axis-aligned boxes, and the winding number that tells inside from out.

An H, a T, an L or a U — any solid whose faces are all perpendicular to an
axis — is a union of boxes with no error; the plant builds them as PyBullet
boxes (exact, and its fastest shape).
"""

from __future__ import annotations

import numpy as np

_AXIS_TOL = 1e-9  # a face normal within this of an axis is axis-aligned
_COORD_TOL = 1e-9  # m: vertex coordinates closer than this are the same grid line
_MAX_GRID_WORK = 2e7  # grid cells × faces of the winding-number test before a rectilinear mesh goes to CoACD
_MAX_LARGEST_FIRST = 4096  # grid cells up to which boxes are chosen largest first (quadratic); beyond, in one sweep


def winding_number(points, vertices, faces) -> np.ndarray:
    """(m,) generalised winding number of a closed mesh at ``points`` (m, 3): 1 inside, 0 outside.

    Sum of the solid angles of the triangles seen from each point over 4π
    (Van Oosterom & Strackee), so no ray casting library is needed.
    """
    points = np.atleast_2d(np.asarray(points, float))
    tri = np.asarray(vertices, float)[np.asarray(faces)]  # (f, 3, 3)
    out = np.empty(len(points))
    step = max(1, int(2e6 // max(len(tri), 1)))  # bounded memory: ~2e6 (point, face) pairs at a time
    for s in range(0, len(points), step):
        p = points[s:s + step]
        a = tri[None, :, 0, :] - p[:, None, :]
        b = tri[None, :, 1, :] - p[:, None, :]
        c = tri[None, :, 2, :] - p[:, None, :]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        numerator = np.einsum("mfi,mfi->mf", a, np.cross(b, c))
        denominator = (
            la * lb * lc
            + np.einsum("mfi,mfi->mf", a, b) * lc
            + np.einsum("mfi,mfi->mf", b, c) * la
            + np.einsum("mfi,mfi->mf", c, a) * lb
        )
        out[s:s + step] = (2.0 * np.arctan2(numerator, denominator)).sum(axis=1) / (4.0 * np.pi)
    return out


def _grid_lines(values) -> np.ndarray:
    values = np.sort(np.asarray(values, float))
    keep = np.concatenate([[True], np.diff(values) > _COORD_TOL])
    return values[keep]


def box_union(vertices, faces) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """The mesh as a union of disjoint axis-aligned boxes (lo (3,), hi (3,)) [m], or None if it is not rectilinear.

    The vertices' coordinates cut space into a grid; the cells inside the mesh
    (by winding number at their centres) are covered by boxes, the largest
    first (each grown from a free cell along x, then y, then z), so an H is
    its two legs and its bar, a T its bar and its stem. Exact for any
    rectilinear solid. None also when the grid is too large to test
    (a mesh with very many distinct coordinates).
    """
    vertices = np.asarray(vertices, float)
    faces = np.asarray(faces)
    tri = vertices[faces]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    if np.any(np.abs(np.abs(normals).max(axis=1) - 1.0) > _AXIS_TOL):
        return None
    lines = [_grid_lines(vertices[:, k]) for k in range(3)]
    shape = tuple(len(g) - 1 for g in lines)
    if np.prod(shape) * len(faces) > _MAX_GRID_WORK:
        return None
    centers = [0.5 * (g[1:] + g[:-1]) for g in lines]
    X, Y, Z = np.meshgrid(*centers, indexing="ij")
    cells = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    free = (winding_number(cells, vertices, faces) > 0.5).reshape(shape)
    widths = [np.diff(g) for g in lines]
    boxes = []
    if free.size > _MAX_LARGEST_FIRST:  # one sweep: each free cell grown in turn
        for i, j, k in zip(*np.nonzero(free)):
            if free[i, j, k]:
                i1, j1, k1 = _grow(free, i, j, k)
                free[i:i1, j:j1, k:k1] = False
                boxes.append((np.array([lines[0][i], lines[1][j], lines[2][k]]),
                              np.array([lines[0][i1], lines[1][j1], lines[2][k1]])))
        return boxes
    while free.any():
        best = None
        for i, j, k in zip(*np.nonzero(free)):
            i1, j1, k1 = _grow(free, i, j, k)
            volume = widths[0][i:i1].sum() * widths[1][j:j1].sum() * widths[2][k:k1].sum()
            if best is None or volume > best[0] * (1 + 1e-12):
                best = (volume, i, i1, j, j1, k, k1)
        _, i, i1, j, j1, k, k1 = best
        free[i:i1, j:j1, k:k1] = False
        boxes.append((np.array([lines[0][i], lines[1][j], lines[2][k]]), np.array([lines[0][i1], lines[1][j1], lines[2][k1]])))
    return boxes


def _grow(free: np.ndarray, i: int, j: int, k: int) -> tuple[int, int, int]:
    nx, ny, nz = free.shape
    i1 = i + 1
    while i1 < nx and free[i1, j, k]:
        i1 += 1
    j1 = j + 1
    while j1 < ny and free[i:i1, j1, k].all():
        j1 += 1
    k1 = k + 1
    while k1 < nz and free[i:i1, j:j1, k1].all():
        k1 += 1
    return i1, j1, k1


def box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)

"""Rigid motions and shapes in the throwing plane (the paper's x–y plane, z = x × y toward the viewer).

Poses follow monogram notation: ``X_WP`` is frame P (a pallet) in W (the
world plane), ``X_PN`` a nest in its pallet, so ``X_WN = X_WP @ X_PN``.
Orientations of 3-D parts in a planar frame are (3, 3) rotations ``R_FP``
(columns: P's axes in F's x, y, z; :mod:`cell.task.files.axes` builds them
from the axes a file names); the paper plane is F's x–y plane. This is all
2-D bookkeeping inside the paper's plane; the conversion to the 3-D world of
the simulator is :mod:`cell.model.frames`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pose2:
    """A frame in the plane: origin (x, y) [m] and angle [rad, counter-clockwise] in its parent."""

    x: float = 0.0
    y: float = 0.0
    angle: float = 0.0

    @property
    def p(self) -> np.ndarray:
        """(2,) origin [m]."""
        return np.array([self.x, self.y])

    @property
    def R(self) -> np.ndarray:
        """(2, 2) rotation."""
        return rot2(self.angle)

    def __matmul__(self, other: Pose2) -> Pose2:
        """X_AC = X_AB @ X_BC."""
        p = self.p + self.R @ other.p
        return Pose2(float(p[0]), float(p[1]), self.angle + other.angle)

    def inverse(self) -> Pose2:
        p = -self.R.T @ self.p
        return Pose2(float(p[0]), float(p[1]), -self.angle)

    def apply(self, points) -> np.ndarray:
        """Points (..., 2) in this frame → parent frame."""
        return np.asarray(points, float) @ self.R.T + self.p


def rot2(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def rot_z(angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` about the plane normal z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def plane_angle(R: np.ndarray, tol: float = 1e-9) -> float | None:
    """The angle of a rotation about z [rad, in (−π, π]], or None if R also tilts z (a turn out of the plane)."""
    R = np.asarray(R, float)
    if abs(R[2, 2] - 1.0) > tol:
        return None
    return float(np.arctan2(R[1, 0], R[0, 0]))


def convex_hull(points) -> np.ndarray:
    """(k, 2) convex hull of 2-D points, counter-clockwise, collinear points dropped (Andrew's monotone chain)."""
    # the distinct points in lexicographic order, as plain floats (the hull runs for every ẏ probe, the braked
    # arm's: a set and a sort of a few tuples are ~10× faster than np.unique(axis=0), with the same points)
    pts = sorted(set(map(tuple, (np.round(np.asarray(points, float), 12) + 0.0).tolist())))
    if len(pts) < 3:
        return np.array(pts, float).reshape(-1, 2)

    def half(seq):
        out: list[list[float]] = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 1e-15:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(o, a, b) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def rectangle(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    """(4, 2) counter-clockwise corners of an axis-aligned rectangle."""
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)


def project(pieces_P, R_FP: np.ndarray, X_WF: Pose2 = Pose2()) -> tuple[np.ndarray, ...]:
    """3-D convex pieces (n, 3) in P → their outlines (k, 2) in the plane W.

    ``R_FP`` turns P into the planar frame F, whose x–y plane is the throwing
    plane; each piece's outline is the convex hull of its vertices' x–y.
    """
    out = []
    for piece in pieces_P:
        q = np.asarray(piece, float) @ np.asarray(R_FP, float).T
        out.append(X_WF.apply(convex_hull(q[:, :2])))
    return tuple(out)


def bounds(pieces) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) over 2-D pieces."""
    allp = np.vstack(pieces)
    return float(allp[:, 0].min()), float(allp[:, 0].max()), float(allp[:, 1].min()), float(allp[:, 1].max())

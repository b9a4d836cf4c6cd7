"""The one conversion between the paper's plane and the 3-D world of PyBullet and Foxglove.

Paper plane P2: x right, y up, origin at the pivot; angles θ, φ counter-clockwise.
World W (PyBullet, Foxglove): z up, gravity −z. The paper's plane is the
world x–z plane:

    paper x → world x,    paper y → world z,    CCW angle a → rotation by a about world −y.

Arm frame A (the paper's u–v frame translated to the pivot): u along the
arm, v normal to its top surface, w = u × v out of the plane = world −y. At
θ = 0, R_WA0 maps (u, v, w) to (x, z, −y); at angle θ, R_WA(θ) = R_W(θ) R_WA0.

A part whose frame is P rests on the arm with rotation R_AP (columns: P's
axes in (u, v, w)); in flight its u–v frame has planar angle φ, so
R_WP = R_W(φ) R_WA0 R_AP. Nothing else in `cell` converts between the two.

Quaternions are (x, y, z, w), as PyBullet uses them. Pure numpy: the model
never imports a simulator.
"""

from __future__ import annotations

import numpy as np

# Columns: the arm's u, v, w axes in the world at θ = 0.
R_WA0 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
# The world axis about which the paper's counter-clockwise angles turn (right-hand rule).
PLANE_NORMAL_W = np.array([0.0, -1.0, 0.0])


def plane_to_world(p) -> np.ndarray:
    """Paper-plane points or vectors (..., 2) [m] → world (..., 3) [m]: (x, y) → (x, 0, y)."""
    p = np.asarray(p, float)
    zeros = np.zeros(p.shape[:-1])
    return np.stack([p[..., 0], zeros, p[..., 1]], axis=-1)


def world_to_plane(p) -> np.ndarray:
    """World points or vectors (..., 3) → paper plane (..., 2): (x, y, z) → (x, z); y is dropped."""
    p = np.asarray(p, float)
    return np.stack([p[..., 0], p[..., 2]], axis=-1)


def spin_from_world(omega_W) -> np.ndarray:
    """World angular velocity (..., 3) → CCW planar angular velocity (...,), its −y component."""
    return -np.asarray(omega_W, float)[..., 1]


def rotation_world(angle: float) -> np.ndarray:
    """(3, 3) R_W(a): the world rotation of a CCW planar angle ``angle`` [rad] (about world −y)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def rotation_arm(theta: float) -> np.ndarray:
    """(3, 3) R_WA(θ): columns are the arm's u, v, w axes in the world at joint angle θ."""
    return rotation_world(theta) @ R_WA0


def planar_angle(R_W):
    """CCW planar angle(s) [rad, in (−π, π]] of world rotation(s) (..., 3, 3) about −y (inverse of :func:`rotation_world`)."""
    R_W = np.asarray(R_W, float)
    angle = np.arctan2(R_W[..., 2, 0], R_W[..., 0, 0])
    return float(angle) if angle.ndim == 0 else angle


def part_rotation(phi: float, R_AP) -> np.ndarray:
    """(3, 3) R_WP of a part whose u–v frame has planar angle ``phi`` [rad]."""
    return rotation_arm(phi) @ np.asarray(R_AP, float)


def part_angle(R_WP, R_AP):
    """Planar angle(s) φ [rad, in (−π, π]] of a part's u–v frame from its world rotation(s) R_WP (..., 3, 3)."""
    return planar_angle(np.asarray(R_WP, float) @ (np.asarray(R_AP, float).T @ R_WA0.T))


def out_of_plane_tilt(R_WP, R_AP):
    """Angle(s) [rad] between the part's w axis and the plane normal (world −y): 0 for a planar pose."""
    w_W = np.asarray(R_WP, float) @ (np.asarray(R_AP, float).T @ np.array([0.0, 0.0, 1.0]))
    tilt = np.arccos(np.clip(w_W @ PLANE_NORMAL_W, -1.0, 1.0))
    return float(tilt) if tilt.ndim == 0 else tilt


def quaternion_from_matrix(R) -> np.ndarray:
    """(4,) unit quaternion (x, y, z, w) of a (3, 3) rotation matrix, w ≥ 0."""
    R = np.asarray(R, float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def matrix_from_quaternion(q) -> np.ndarray:
    """Rotation matrix (..., 3, 3) of quaternion(s) (..., 4) (x, y, z, w), normalised first."""
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    )
    return R.reshape(q.shape[:-1] + (3, 3))


def arm_to_plane(theta: float, p_A) -> np.ndarray:
    """Arm-frame in-plane coordinates (..., 2) (u, v) [m] → paper plane (..., 2) at joint angle θ."""
    c, s = np.cos(theta), np.sin(theta)
    p_A = np.asarray(p_A, float)
    return np.stack([c * p_A[..., 0] - s * p_A[..., 1], s * p_A[..., 0] + c * p_A[..., 1]], axis=-1)

"""The planar cell as 3-D boxes and meshes: for the plant (:mod:`cell.sim.cell_world`) and for the log's scene.

The task layer describes the cell in the paper's plane (x right, y up,
planar frames ``X_WP``, part rotations ``R_FP`` with z toward the viewer).
Lifting to the world of PyBullet and Foxglove uses :mod:`cell.model.frames`
only: plane points go through ``plane_to_world``, planar angles through
``rotation_world``, and a part rotation written in the plane's (x, y, z)
becomes ``R_WA0 @ R`` (R_WA0 maps the plane's x, y, z to world x, z, −y).
Bodies of the cell span ``DEPTH`` across the plane (world y).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.model import frames
from cell.sim.cell_world import Box3, PlacedBody, StaticBody
from cell.task import R_AP
from cell.sim.settings import part_body
from cell.task.geometry.planar import Pose2

DEPTH = 0.10  # m: pallets, obstacles and the conveyor across the throwing plane (a part is ≤ 30 mm thick)

WOOD = (0.76, 0.60, 0.42, 1.0)
STEEL = (0.55, 0.57, 0.60, 1.0)
DARK = (0.25, 0.25, 0.28, 1.0)
FIXTURE = (0.30, 0.45, 0.80, 1.0)
PART = (0.95, 0.55, 0.15, 1.0)
TEACH = (0.55, 0.75, 0.95, 1.0)  # a learning trial's part
ARM = (0.75, 0.77, 0.80, 1.0)
RUBBER = (0.15, 0.15, 0.15, 1.0)


def rect_box(X: Pose2, rect, depth: float = DEPTH) -> Box3:
    """The box of a rectangle (x0, x1, y0, y1) [m] given in the planar frame X."""
    x0, x1, y0, y1 = rect
    centre = X.apply(np.array([(x0 + x1) / 2, (y0 + y1) / 2]))
    q = frames.quaternion_from_matrix(frames.rotation_world(X.angle))
    return Box3(tuple(frames.plane_to_world(centre)), tuple(q), ((x1 - x0) / 2, depth / 2, (y1 - y0) / 2))


def polygon_box(corners, depth: float = DEPTH) -> Box3:
    """The box of a rectangle given by its four corners (4, 2) in the plane, counter-clockwise."""
    c = np.asarray(corners, float)
    edge = c[1] - c[0]
    angle = float(np.arctan2(edge[1], edge[0]))
    a, b = np.linalg.norm(c[1] - c[0]), np.linalg.norm(c[2] - c[1])
    centre = c.mean(axis=0)
    return rect_box(Pose2(float(centre[0]), float(centre[1]), angle), (-a / 2, a / 2, -b / 2, b / 2), depth)


def static_bodies(scene) -> tuple[StaticBody, ...]:
    """Pallets (pockets, walls, ledges), obstacles and the conveyor of a :class:`cell.task.geometry.scene.Scene`."""
    out = [StaticBody(p.name, "pallet", tuple(rect_box(p.X_WP, r) for r in p.rects)) for p in scene.pallets]
    for name, pieces in scene.obstacles:
        out.append(StaticBody(name, "conveyor" if name == "conveyor" else "obstacle", tuple(polygon_box(pc) for pc in pieces)))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class WorldPose:
    """A part's base frame in the world: CoM p (3,) m and R_WP (3, 3)."""

    p: np.ndarray
    R: np.ndarray

    @property
    def quat(self) -> np.ndarray:
        return frames.quaternion_from_matrix(self.R)

    def compose(self, other: WorldPose) -> WorldPose:
        return WorldPose(self.p + self.R @ other.p, self.R @ other.R)

    def inverse(self) -> WorldPose:
        return WorldPose(-self.R.T @ self.p, self.R.T)

    def error_to(self, other: WorldPose, R_AP) -> tuple[float, float, float]:
        """(distance [m], |Δφ| [rad], tilt [rad]) from this pose to ``other`` of a part in resting pose R_AP.

        Δφ is the turn in the throwing plane (the orientation a throw controls,
        wrapped to (−π, π]); the tilt is the angle between the two poses' plane
        normals (a turn out of the plane, which no throw commands).
        """
        R_AP = np.asarray(R_AP, float)
        d_phi = frames.part_angle(other.R, R_AP) - frames.part_angle(self.R, R_AP)
        d_phi = (d_phi + np.pi) % (2 * np.pi) - np.pi
        w = R_AP.T @ np.array([0.0, 0.0, 1.0])
        cos_tilt = float(np.clip((self.R @ w) @ (other.R @ w), -1.0, 1.0))
        return float(np.linalg.norm(other.p - self.p)), float(abs(d_phi)), float(np.arccos(cos_tilt))


def placed_pose(placed) -> WorldPose:
    """The world pose of a :class:`cell.task.geometry.scene.Placed` (its CoM in the plane, world y = 0)."""
    return WorldPose(frames.plane_to_world(placed.com), frames.R_WA0 @ placed.R_WP)


def goal_pose_world(x: float, y: float, phi: float, pose) -> WorldPose:
    """The world pose of a part whose CoM is at (x, y) with its u–v frame at φ, resting pose ``pose``."""
    return WorldPose(frames.plane_to_world(np.array([x, y])), frames.part_rotation(phi, R_AP(pose)))


def placed_body(name: str, part, where: WorldPose, dynamic: bool = False) -> PlacedBody:
    """A part (:class:`cell.task.files.load.PartSpec`) in the plant at ``where``."""
    return PlacedBody(name, part_body(part), tuple(where.p), tuple(where.quat), dynamic)


def arm_boxes(spec, placement) -> list[tuple[tuple, tuple, tuple]]:
    """(centre, size, colour) of the arm's boxes in its link frame (x along u, z along v) for a throw's placement.

    The same boxes as :meth:`cell.sim.world.World._build_arm` (visual only).
    """
    arm, st = spec.arm, spec.stoppers
    L, W, t = arm.plate_length, arm.plate_width, arm.plate_thickness
    h, hs, s = arm.thrower_plate_thickness, arm.stopper_height, st.thickness
    lo, hi = placement.inner_face - s - 0.005, placement.outer_face + s + 0.005
    return [
        ((-arm.pivot_offset, 0.0, -t / 2), (L, W, t), ARM),
        (((lo + hi) / 2, 0.0, h / 2), (hi - lo, W, max(h, 1e-4)), RUBBER),
        ((placement.outer_face + s / 2, 0.0, h + hs / 2), (s, W, hs), STEEL),
        ((placement.inner_face - s / 2, 0.0, h + hs / 2), (s, W, hs), STEEL),
    ]


def part_mesh(part) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) about the CoM in the part frame [m], faces (f, 3)) of a loaded part."""
    mesh = part.mesh
    return np.asarray(mesh.vertices, float) - np.asarray(mesh.center_mass, float), np.asarray(mesh.faces, int)

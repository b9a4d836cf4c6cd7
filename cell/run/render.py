"""Camera images of a throw: the throwing plane as the flight camera sees it, drawn from the plant's truth.

The flight camera looks at the throwing plane along world +y (from −y), so
its picture is the paper's plane itself: x right, y up. Each image shows the
cell (pallets, obstacles, fixtures and placed parts), the arm at its angle,
the flying part and its markers, drawn with Pillow as JPEG. Cheap (~1 ms an
image at 480 x 360), so the log can carry them at a modest rate.
"""

from __future__ import annotations

import io

import numpy as np
from PIL import Image, ImageDraw

from cell.model import frames
from cell.task.geometry.planar import convex_hull
from cell.task.geometry.shapes import part_pieces

WIDTH, HEIGHT = 480, 360
VIEW = (-0.70, 0.70, -0.45, 0.60)  # x0, x1, y0, y1 of the plane in view [m]
BACKGROUND = (245, 245, 240)


def _rgb(rgba) -> tuple[int, int, int]:
    return tuple(int(255 * c) for c in rgba[:3])


class Renderer:
    """Draws the plane view. ``statics``: list of (polygons (k, 2) m, colour); parts as (part spec, pose, colour)."""

    def __init__(self, statics, view=VIEW, size=(WIDTH, HEIGHT)):
        self.view, self.size = view, size
        x0, x1, y0, y1 = view
        self.scale = min(size[0] / (x1 - x0), size[1] / (y1 - y0))
        self.base = Image.new("RGB", size, BACKGROUND)
        self._draw_polygons(ImageDraw.Draw(self.base), statics)
        self._pieces: dict[str, list[np.ndarray]] = {}

    def _px(self, pts) -> list[tuple[float, float]]:
        pts = np.asarray(pts, float)
        x0, _, _, y1 = self.view
        return [(float((x - x0) * self.scale), float((y1 - y) * self.scale)) for x, y in pts]

    def _draw_polygons(self, draw, polygons) -> None:
        for poly, rgba in polygons:
            draw.polygon(self._px(poly), fill=_rgb(rgba), outline=(60, 60, 60))

    def part_outline(self, part, p_W, R_WP) -> list[np.ndarray]:
        """The part's convex pieces as plane polygons at world pose (p_W (3,) CoM, R_WP)."""
        if part.name not in self._pieces:
            com = np.asarray(part.mesh.center_mass, float)
            self._pieces[part.name] = [np.asarray(pc, float) - com for pc in part_pieces(part)]
        out = []
        for piece in self._pieces[part.name]:
            world = np.asarray(p_W, float) + piece @ np.asarray(R_WP, float).T
            out.append(convex_hull(frames.world_to_plane(world)))
        return out

    def placed_layer(self, placed) -> Image.Image:
        """The base image with the placed parts drawn in: ``placed`` of (part spec, p_W, R_WP, colour)."""
        img = self.base.copy()
        draw = ImageDraw.Draw(img)
        for part, p, R, rgba in placed:
            self._draw_polygons(draw, [(poly, rgba) for poly in self.part_outline(part, p, R)])
        return img

    def frame(self, layer: Image.Image, arm_polygon, part_polygons, markers, label: str, quality: int = 80) -> bytes:
        """One JPEG: ``layer`` (from :meth:`placed_layer`), the arm, the part and its markers (m, 2)."""
        img = layer.copy()
        draw = ImageDraw.Draw(img)
        draw.polygon(self._px(arm_polygon), fill=(190, 192, 196), outline=(60, 60, 60))
        for poly in part_polygons:
            draw.polygon(self._px(poly), fill=(242, 140, 38), outline=(90, 40, 0))
        for x, y in self._px(markers):
            draw.ellipse((x - 2, y - 2, x + 2, y + 2), fill=(20, 120, 20))
        draw.text((6, 6), label, fill=(0, 0, 0))
        buf = io.BytesIO()
        img.save(buf, format="JPEG", quality=quality)
        return buf.getvalue()


def arm_polygon(theta: float, length: float, thickness: float, pivot_offset: float) -> np.ndarray:
    """(4, 2) the arm's main plate in the plane at joint angle θ (its top surface through the pivot)."""
    u0, u1 = -pivot_offset - length / 2, -pivot_offset + length / 2
    corners = np.array([[u0, -thickness], [u1, -thickness], [u1, 0.0], [u0, 0.0]])
    return frames.arm_to_plane(theta, corners)

"""How far a set of convex pieces is from the mesh it stands for: volume, Hausdorff distance, uncovered reach.

- ``volume_excess``: (vol(∪ pieces) − vol(mesh)) / vol(mesh), the union's
  volume from the pieces' volumes less their pairwise overlaps (exact unless
  three pieces overlap in one place);
- ``hausdorff_m``: the symmetric Hausdorff distance between the union's
  surface and the mesh's, from seeded samples of both surfaces: exact
  point–triangle distances from the union's samples farthest from the mesh,
  and the other way each mesh sample's depth inside the piece it lies deepest
  in, or its reach outside them all (so within the sample spacing,
  ``spacing_m``, of the truth, from below);
- ``uncovered_m``: how far any mesh vertex or surface sample lies outside every
  piece (0 when the pieces contain the mesh).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .box_union import winding_number

if TYPE_CHECKING:  # trimesh and scipy are imported where a decomposition is measured: a cached part needs neither
    import trimesh
    from scipy.spatial import ConvexHull

SAMPLES = 8000  # surface samples of the mesh, and as many of the pieces' union
EXACT_CANDIDATES = 256  # the union's samples farthest from the mesh whose distance is computed exactly


@dataclass(frozen=True)
class PiecesError:
    """A decomposition's error against its mesh (see the module docstring); lengths in m."""

    volume_excess: float
    hausdorff_m: float
    uncovered_m: float
    spacing_m: float = 0.0

    @classmethod
    def exact(cls) -> PiecesError:
        return cls(0.0, 0.0, 0.0, 0.0)

    def as_dict(self) -> dict:
        return {"volume_excess": self.volume_excess, "hausdorff_m": self.hausdorff_m, "uncovered_m": self.uncovered_m,
                "spacing_m": self.spacing_m}


def measure(mesh: trimesh.Trimesh, pieces: tuple[np.ndarray, ...], seed: int = 0) -> PiecesError:
    """The error of ``pieces`` ((n_i, 3) hull vertices each, m) against the closed ``mesh`` [m]."""
    from scipy.spatial import ConvexHull, cKDTree

    hulls = [ConvexHull(np.asarray(p, float)) for p in pieces]
    volume = float(mesh.volume)
    union = sum(h.volume for h in hulls) - _pairwise_overlap(hulls)
    rng = np.random.default_rng(seed)
    m_points = np.vstack([np.asarray(mesh.vertices, float), _sample(mesh, SAMPLES, rng)])
    u_points = _union_surface(pieces, hulls, rng)
    uncovered = float(_outside(m_points, hulls).max(initial=0.0))
    spacing = float(np.sqrt(mesh.area / SAMPLES))
    # union → mesh: exact distances from the union's samples outside the mesh that look farthest from it (a union
    # sample inside the mesh lies on a crack between two pieces' cut faces: the mesh's reach outside the pieces,
    # ``uncovered``, counts it)
    outside = u_points[winding_number(u_points, mesh.vertices, mesh.faces) < 0.5]
    approx = cKDTree(m_points).query(outside)[0] if len(outside) else np.zeros(0)
    far = outside[np.argsort(approx)[-EXACT_CANDIDATES:]]
    u_to_m = float(point_mesh_distance(far, np.asarray(mesh.triangles, float)).max(initial=0.0))
    # mesh → union: a mesh point outside the union is at least its reach outside; one inside is at least its depth
    # in the piece it lies deepest in from the union's surface (exact when that piece alone covers around it)
    depth = np.max([-(m_points @ h.equations[:, :3].T + h.equations[:, 3]).max(axis=1) for h in hulls], axis=0)
    m_to_u = float(max(uncovered, depth.max(initial=0.0)))
    return PiecesError((union - volume) / volume, max(u_to_m, m_to_u), uncovered, spacing)


def _sample(mesh: trimesh.Trimesh, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` points on the surface, area-weighted, from ``rng`` (trimesh's sampler takes only a seed)."""
    tri = np.asarray(mesh.triangles, float)
    area = np.asarray(mesh.area_faces, float)
    face = rng.choice(len(tri), size=count, p=area / area.sum())
    r1, r2 = rng.random(count), rng.random(count)
    s = np.sqrt(r1)
    a, b, c = tri[face, 0], tri[face, 1], tri[face, 2]
    return (1 - s)[:, None] * a + (s * (1 - r2))[:, None] * b + (s * r2)[:, None] * c


def _union_surface(pieces, hulls, rng) -> np.ndarray:
    """Samples of the union's surface: each piece's surface (by area) and vertices, less what another piece covers."""
    import trimesh

    areas = np.array([h.area for h in hulls])
    out = []
    for k, (p, h) in enumerate(zip(pieces, hulls)):
        piece = trimesh.Trimesh(np.asarray(p, float), h.simplices, process=False)
        n = max(16, int(round(SAMPLES * areas[k] / areas.sum())))
        pts = np.vstack([np.asarray(p, float), _sample(piece, n, rng)])
        others = [o for j, o in enumerate(hulls) if j != k]
        if others:
            depth = np.max([-(pts @ o.equations[:, :3].T + o.equations[:, 3]).max(axis=1) for o in others], axis=0)
            pts = pts[depth < -1e-7]  # on or inside another piece (a face two pieces share): not on the union's surface
        out.append(pts)
    return np.vstack(out)


def _outside(points: np.ndarray, hulls) -> np.ndarray:
    """(m,) a lower bound on each point's distance outside the union (0 inside): the nearest piece's largest face
    offset (exact where the nearest feature is a face)."""
    per_piece = [np.maximum((points @ h.equations[:, :3].T + h.equations[:, 3]).max(axis=1), 0.0) for h in hulls]
    return np.min(per_piece, axis=0)


def _pairwise_overlap(hulls) -> float:
    total = 0.0
    boxes = [(h.points[h.vertices].min(axis=0), h.points[h.vertices].max(axis=0)) for h in hulls]
    for i in range(len(hulls)):
        for j in range(i + 1, len(hulls)):
            lo = np.maximum(boxes[i][0], boxes[j][0])
            hi = np.minimum(boxes[i][1], boxes[j][1])
            if np.any(hi - lo <= 1e-12):
                continue
            total += _intersection_volume(hulls[i], hulls[j])
    return total


def _intersection_volume(a: ConvexHull, b: ConvexHull) -> float:
    """Volume of the intersection of two convex hulls (0 when they only touch)."""
    from scipy.optimize import linprog
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    eq = np.vstack([a.equations, b.equations])  # n·x + d ≤ 0 inside
    norm = np.linalg.norm(eq[:, :3], axis=1)
    # the Chebyshev centre: the deepest interior point, and its depth r
    res = linprog(c=[0, 0, 0, -1], A_ub=np.column_stack([eq[:, :3], norm]), b_ub=-eq[:, 3],
                  bounds=[(None, None)] * 3 + [(0, None)], method="highs")
    if not res.success or res.x[3] <= 1e-9:
        return 0.0
    try:
        hs = HalfspaceIntersection(eq, res.x[:3])
        return float(ConvexHull(hs.intersections).volume)
    except Exception:  # qhull on a sliver: the overlap is negligible
        return 0.0


def point_mesh_distance(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(m,) exact distance of each point (m, 3) to the nearest of ``triangles`` (f, 3, 3) (Ericson's closest point)."""
    out = np.empty(len(points))
    step = max(1, int(1e6 // max(len(triangles), 1)))
    for s in range(0, len(points), step):
        p = points[s:s + step, None, :]
        out[s:s + step] = np.sqrt(_closest_sq(p, triangles[None, :, 0], triangles[None, :, 1], triangles[None, :, 2]).min(axis=1))
    return out


def _closest_sq(p, a, b, c) -> np.ndarray:
    """Squared distance from points p to triangles (a, b, c), broadcast over leading axes."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    bp = p - b
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    cp = p - c
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v = np.where(denom != 0, vb / denom, 0.0)
        w = np.where(denom != 0, vc / denom, 0.0)
        q = a + ab * v[..., None] + ac * w[..., None]  # inside the face
        # edges
        t_ab = np.clip(np.where(d1 - d3 != 0, d1 / (d1 - d3), 0.0), 0, 1)
        t_ac = np.clip(np.where(d2 - d6 != 0, d2 / (d2 - d6), 0.0), 0, 1)
        t_bc = np.clip(np.where((d4 - d3) + (d5 - d6) != 0, (d4 - d3) / ((d4 - d3) + (d5 - d6)), 0.0), 0, 1)
    candidates = [
        (d1 <= 0) & (d2 <= 0), a,
        (d3 >= 0) & (d4 <= d3), b,
        (d6 >= 0) & (d5 <= d6), c,
        (vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * t_ab[..., None],
        (vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * t_ac[..., None],
        (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), b + (c - b) * t_bc[..., None],
    ]
    result = q
    for cond, point in reversed(list(zip(candidates[::2], candidates[1::2]))):
        result = np.where(cond[..., None], np.broadcast_to(point, result.shape), result)
    diff = p - result
    return _dot(diff, diff)


def _dot(x, y) -> np.ndarray:
    return np.einsum("...i,...i->...", x, y)

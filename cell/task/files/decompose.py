"""Decomposing a closed mesh into convex pieces (see :mod:`.pieces` for what comes out and why).

A convex mesh is its hull; a rectilinear one an exact union of boxes
(:mod:`.box_union`); any other is decomposed by CoACD, seeded, its
concavity threshold lowered until the pieces are within the bounds, and
cached beside the mesh (:mod:`.pieces_cache`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from cell.limits import MAX_DECOMPOSED_FACES

from . import pieces_cache
from .box_union import box_corners, box_union
from . import pieces as bounds
from .pieces import COACD_THRESHOLDS, DecompositionError, Pieces, mesh_digest, within_bounds
from .pieces_error import PiecesError, measure

__all__ = ["convex_pieces"]


def convex_pieces(mesh: trimesh.Trimesh, cache_dir: Path | None = None, name: str = "mesh") -> Pieces:
    """The convex pieces of a closed mesh [m] (see the module docstring).

    Parameters
    ----------
    mesh : closed, consistently wound, vertices in m, in P.
    cache_dir : where a CoACD decomposition is cached (None: not cached).
    name : the mesh file's stem, for the cache file's name.

    Raises
    ------
    DecompositionError — no CoACD threshold brings the pieces within the bounds.
    """
    boxes = box_union(mesh.vertices, mesh.faces)  # first: a box is convex too, and the plant builds boxes exactly
    if boxes:
        corners = tuple(box_corners(lo, hi) for lo, hi in boxes)
        return Pieces(corners, "boxes", PiecesError.exact())
    hull = mesh.convex_hull
    if abs(float(hull.volume) - float(mesh.volume)) <= 1e-9 * float(hull.volume):
        return Pieces((np.asarray(hull.vertices, float).copy(),), "hull", PiecesError.exact())
    digest = mesh_digest(mesh)
    if len(mesh.faces) > MAX_DECOMPOSED_FACES:
        raise DecompositionError(
            f"is concave with slanted faces and has {len(mesh.faces)} triangles: at most {MAX_DECOMPOSED_FACES} for its "
            "convex decomposition (CoACD's time grows with them: ~1 min at 5,000); simplify the mesh")
    if cache_dir is not None:
        hit = pieces_cache.read(cache_dir, name, digest, mesh)
        if hit is not None:
            return hit
    pieces = _coacd(mesh)
    if cache_dir is not None:
        pieces_cache.write(cache_dir, name, digest, pieces)
    return pieces


def _coacd(mesh: trimesh.Trimesh) -> Pieces:
    import coacd

    coacd.set_log_level("off")  # it logs to stdout, which `cell ... --json` owns
    cm = coacd.Mesh(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int32))
    tried = []
    for threshold in COACD_THRESHOLDS:
        parts = coacd.run_coacd(cm, threshold=threshold, seed=0)
        vertices = tuple(np.asarray(trimesh.convex.convex_hull(np.asarray(v, float)).vertices, float) for v, _ in parts)
        error = measure(mesh, vertices)
        pieces = Pieces(vertices, "coacd", error, threshold)
        tried.append(pieces)
        if len(vertices) <= bounds.MAX_PIECES and within_bounds(error):
            return pieces
    best = min(tried, key=lambda p: p.error.hausdorff_m)
    raise DecompositionError(
        f"no convex decomposition within the bounds (CoACD at thresholds {', '.join(f'{t:g}' for t in COACD_THRESHOLDS)}; "
        f"best: {best.describe()}; at most Hausdorff {bounds.HAUSDORFF_MAX_M * 1e3:g} mm, "
        f"uncovered {bounds.UNCOVERED_MAX_M * 1e3:g} mm, "
        f"{bounds.MAX_PIECES} pieces): simplify the mesh or split the part"
    )

"""A part as convex pieces in its part frame P [m]: one set that the compiler sweeps and the plant collides.

How a mesh becomes pieces:

- a convex mesh (its volume that of its hull) is one piece, its hull;
- a rectilinear one (every face normal along an axis: box, H, T, L, U …) is an
  exact union of axis-aligned boxes (:func:`box_union`), which the plant builds
  as boxes;
- any other closed mesh is decomposed by CoACD (collision-aware approximate
  convex decomposition, Wei et al., SIGGRAPH 2022; ``pip install coacd``),
  seeded, with the concavity threshold lowered until the pieces lie within
  :data:`HAUSDORFF_MAX_M` of the mesh, and cached beside the mesh
  (:mod:`.pieces_cache`).

:func:`~.decompose.convex_pieces` makes them; this module says what they are.

Every decomposition carries its error against the mesh (:mod:`.pieces_error`):
the pieces' volume beyond the mesh's, the Hausdorff distance between their
union's surface and the mesh's, and how far the mesh reaches outside the
pieces — which must stay within the clearance sweep's tolerance, so that a
flight the compiler certifies clear is clear for the mesh too.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .pieces_error import PiecesError

if TYPE_CHECKING:
    import trimesh

# A decomposition may bulge this far beyond the mesh (the catch gap of a nest is 1 mm; a bulge shows as a
# part that lands or mates that much early).
HAUSDORFF_MAX_M = 1.0e-3
# The mesh may reach this far outside its pieces: the certified sweep's own tolerance (clearance.TOL_M).
UNCOVERED_MAX_M = 5.0e-5
# CoACD's concavity thresholds, tried in turn until the pieces are within the bounds (its default is 0.05).
COACD_THRESHOLDS = (0.05, 0.03, 0.02, 0.01)
MAX_PIECES = 64  # more pieces than this and the plant's contacts and the sweep slow down more than they gain


@dataclass(frozen=True)
class Pieces:
    """A part as convex pieces, in the part frame P.

    Attributes
    ----------
    vertices : tuple of (n_i, 3) float arrays, m — each piece's hull vertices.
    method : ``hull`` (a convex mesh), ``boxes`` (an exact union of boxes) or ``coacd``.
    error : the decomposition against the mesh (zero for ``hull`` and ``boxes``: exact).
    threshold : CoACD's concavity threshold that met the bounds (None for the exact methods).
    cached : the pieces were read from the cache beside the mesh.
    """

    vertices: tuple[np.ndarray, ...] = field(repr=False)
    method: str
    error: PiecesError
    threshold: float | None = None
    cached: bool = False

    @property
    def count(self) -> int:
        return len(self.vertices)

    @property
    def boxes(self) -> bool:
        """Every piece is an axis-aligned box (the plant builds boxes: exact, and PyBullet's fastest shape)."""
        return self.method == "boxes"

    def describe(self) -> str:
        """One line: how many pieces, how, and how far from the mesh."""
        how = {"hull": "its convex hull", "boxes": "an exact union of boxes"}.get(self.method)
        if how is None:
            how = f"CoACD at threshold {self.threshold:g}"
        e = self.error
        return (f"{self.count} convex piece{'s' * (self.count != 1)} ({how}): volume {e.volume_excess * 100:+.2f} %, "
                f"Hausdorff {e.hausdorff_m * 1e3:.3f} mm, uncovered {e.uncovered_m * 1e3:.3f} mm")


class DecompositionError(ValueError):
    """No decomposition of the mesh meets the bounds; the message says by how much."""


def mesh_digest(mesh: trimesh.Trimesh) -> str:
    """sha256 of the mesh as decomposed (vertices in m and faces, as arrays): the cache's key."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype="<i8").tobytes())
    return h.hexdigest()


def within_bounds(error: PiecesError) -> bool:
    return error.hausdorff_m <= HAUSDORFF_MAX_M and error.uncovered_m <= UNCOVERED_MAX_M

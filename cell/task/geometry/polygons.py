"""Unions of convex polygons as padded arrays, and their signed distances in one batched operation.

The clearance sweep (:mod:`cell.task.geometry.clearance`) asks for the distance between
the part (a few convex pieces) and a body (a few convex pieces) at many
instants, for many bodies at once. One polygon pair at a time, the cost is
Python and numpy call overhead, not arithmetic; here every piece of the part
meets every piece of its body at every instant in one set of array
operations over axes (instant n, part piece p, body piece q, part vertex k,
body vertex m).

Polygons of different vertex counts share one array by padding: a padded
slot repeats the polygon's first vertex and first edge (start, edge vector,
normal, offset), and a union padded to more pieces repeats its first piece.
Every quantity below is a min or a max over vertices, edges or pieces, which
a repeated entry cannot change, so padding leaves every distance exactly as
it is without it.

Signed distance between two convex polygons: the exact Euclidean distance
when they are apart (the nearest vertex–edge pair, both ways), minus the
penetration depth (the separating-axis overlap on the edge normals) when
they overlap — the same formula, term for term, as the one-pair code kept in
``tests/clearance_reference.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Polygons:
    """Convex polygons, counter-clockwise, padded to ``m`` vertices each (see the module docstring).

    Each field is a (..., q, m) float array, one per coordinate (contiguous: the batched arithmetic below
    runs several times faster on them than on interleaved (x, y) pairs).

    Attributes
    ----------
    x, y : m — vertex i, the start of edge i (i → i+1).
    x1, y1 : m — vertex i+1, the end of edge i.
    ex, ey : m — edge vectors, end − start.
    length2 : m² — squared edge lengths.
    nx, ny : unit outward normals of the edges.
    offset : m — ``normal · start``: the polygon is {p : normal · p ≤ offset}.
    """

    x: np.ndarray
    y: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    length2: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    offset: np.ndarray

    @classmethod
    def of(cls, pieces, vertices: int | None = None, count: int | None = None) -> Polygons:
        """Pad ``pieces`` (each (k, 2), counter-clockwise) to ``vertices`` vertices and ``count`` pieces."""
        pieces = [np.asarray(p, float) for p in pieces]
        m = max(vertices or 0, max(len(p) for p in pieces))
        q = max(count or 0, len(pieces))
        start = np.empty((q, m, 2))
        end = np.empty((q, m, 2))
        for i in range(q):
            p = pieces[i] if i < len(pieces) else pieces[0]
            k = len(p)
            start[i, :k], end[i, :k] = p, np.roll(p, -1, axis=0)
            start[i, k:], end[i, k:] = p[0], p[1 % k]
        return cls.from_edges(start[..., 0].copy(), start[..., 1].copy(), end[..., 0].copy(), end[..., 1].copy())

    @classmethod
    def from_edges(cls, x, y, x1, y1) -> Polygons:
        """From edge starts and ends, coordinate by coordinate; normals and offsets computed as the reference does."""
        ex, ey = x1 - x, y1 - y
        length = np.sqrt(ey * ey + ex * ex)  # |(e_y, −e_x)|, the reference's normal before it is scaled
        nx, ny = ey / length, -ex / length
        return cls(x, y, x1, y1, ex, ey, ex * ex + ey * ey, nx, ny, x * nx + y * ny)

    @property
    def vertices(self) -> int:
        return self.x.shape[-1]

    @property
    def count(self) -> int:
        return self.x.shape[-2]

    def fields(self) -> tuple[np.ndarray, ...]:
        return tuple(getattr(self, f) for f in _FIELDS)

    def padded(self, vertices: int, count: int) -> Polygons:
        """The same polygons padded to more vertices and pieces (repeats of vertex / piece 0)."""
        q, m = self.count, self.vertices
        if (q, m) == (count, vertices):
            return self
        vi = np.concatenate([np.arange(m), np.zeros(vertices - m, int)])
        qi = np.concatenate([np.arange(q), np.zeros(count - q, int)])
        pick = np.ix_(qi, vi)
        return Polygons(*(a[pick] for a in self.fields()))

    def take(self, index: np.ndarray) -> Polygons:
        """Unions of a stack (:func:`stack`) picked by ``index`` (n,): arrays (n, q, m)."""
        return Polygons(*(a[index] for a in self.fields()))

    def repeated(self, n: int) -> Polygons:
        """This union at n instants (a view): arrays (n, q, m)."""
        return Polygons(*(np.broadcast_to(a, (n, *a.shape)) for a in self.fields()))

    def placed(self, p: np.ndarray, phi: np.ndarray) -> Polygons:
        """These polygons (in a moving frame) at n poses: CoM ``p`` (n, 2) [m], angle ``phi`` (n,) [rad]; arrays (n, q, m)."""
        c, s = np.cos(phi)[:, None, None], np.sin(phi)[:, None, None]
        px, py = p[:, 0][:, None, None], p[:, 1][:, None, None]
        x, y, x1, y1 = self.x[None], self.y[None], self.x1[None], self.y1[None]
        return Polygons.from_edges(c * x - s * y + px, s * x + c * y + py, c * x1 - s * y1 + px, s * x1 + c * y1 + py)


_FIELDS = ("x", "y", "x1", "y1", "ex", "ey", "length2", "nx", "ny", "offset")


def stack(sets) -> Polygons:
    """Several unions, padded to one shape and stacked: arrays (b, q, m)."""
    m = max(s.vertices for s in sets)
    q = max(s.count for s in sets)
    padded = [s.padded(m, q) for s in sets]
    return Polygons(*(np.stack([getattr(s, f) for s in padded]) for f in _FIELDS))


def signed_distances(P: Polygons, Q: Polygons) -> np.ndarray:
    """Signed distance between two unions of convex polygons at n instants, the smallest over every piece pair.

    Parameters
    ----------
    P : arrays (n, p, k) — the moving union placed at n instants (:meth:`Polygons.placed`).
    Q : arrays (n, q, m) — the union each instant is measured against.

    Returns
    -------
    (n,) float, m — the Euclidean distance when apart, minus the penetration depth when overlapping.
    """
    n, p, k = P.x.shape
    q, m = Q.x.shape[1:]
    # axes (n, p, q, k, m)
    px, py = P.x[:, :, None, :, None], P.y[:, :, None, :, None]
    pex, pey = P.ex[:, :, None, :, None], P.ey[:, :, None, :, None]
    qx, qy = Q.x[:, None, :, None, :], Q.y[:, None, :, None, :]
    qex, qey = Q.ex[:, None, :, None, :], Q.ey[:, None, :, None, :]
    # separating axes: Q's edge normals (P's vertices beyond each), then P's
    gap_q = ((px * Q.nx[:, None, :, None, :] + py * Q.ny[:, None, :, None, :]).min(axis=3)
             - Q.offset[:, None, :, :]).max(axis=3)
    gap_p = ((qx * P.nx[:, :, None, :, None] + qy * P.ny[:, :, None, :, None]).min(axis=4)
             - P.offset[:, :, None, :]).max(axis=3)
    sat = np.maximum(gap_q, gap_p)  # (n, p, q)
    # vertices of P to edges of Q
    xx, xy = px - qx, py - qy
    s = np.clip((xx * qex + xy * qey) / Q.length2[:, None, :, None, :], 0.0, 1.0)
    dx, dy = xx - s * qex, xy - s * qey
    d1 = (dx * dx + dy * dy).reshape(n, p, q, k * m).min(axis=3)
    # vertices of Q to edges of P (Y = −X)
    yx, yy = -xx, -xy
    s = np.clip((yx * pex + yy * pey) / P.length2[:, :, None, :, None], 0.0, 1.0)
    dx, dy = yx - s * pex, yy - s * pey
    d2 = (dx * dx + dy * dy).reshape(n, p, q, k * m).min(axis=3)
    out = np.where(sat > 0.0, np.sqrt(np.minimum(d1, d2)), sat)
    return out.reshape(n, p * q).min(axis=1)

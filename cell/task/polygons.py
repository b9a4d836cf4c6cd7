"""Unions of convex polygons as padded arrays, and their signed distances in one batched operation.

The clearance sweep (:mod:`cell.task.clearance`) asks for the distance between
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

    Attributes
    ----------
    start : (q, m, 2) float, m — vertex i, the start of edge i (i → i+1).
    end : (q, m, 2) float, m — vertex i+1, the end of edge i.
    edge : (q, m, 2) float, m — edge vectors, ``end − start``.
    length2 : (q, m) float, m² — squared edge lengths.
    normal : (q, m, 2) float — unit outward normals of the edges.
    offset : (q, m) float, m — ``normal · start``: the polygon is {x : normal · x ≤ offset}.
    """

    start: np.ndarray
    end: np.ndarray
    edge: np.ndarray
    length2: np.ndarray
    normal: np.ndarray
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
        return cls.from_edges(start, end)

    @classmethod
    def from_edges(cls, start: np.ndarray, end: np.ndarray) -> Polygons:
        """From edge starts and ends (..., m, 2); normals and offsets computed as the reference does."""
        edge = end - start
        n = np.stack([edge[..., 1], -edge[..., 0]], axis=-1)
        normal = n / np.sqrt(n[..., 0] * n[..., 0] + n[..., 1] * n[..., 1])[..., None]
        offset = start[..., 0] * normal[..., 0] + start[..., 1] * normal[..., 1]
        return cls(start, end, edge, edge[..., 0] * edge[..., 0] + edge[..., 1] * edge[..., 1], normal, offset)

    @property
    def vertices(self) -> int:
        return self.start.shape[-2]

    @property
    def count(self) -> int:
        return self.start.shape[-3]

    def padded(self, vertices: int, count: int) -> Polygons:
        """The same polygons padded to more vertices and pieces (repeats of vertex / piece 0)."""
        q, m = self.count, self.vertices
        if (q, m) == (count, vertices):
            return self
        vi = np.concatenate([np.arange(m), np.zeros(vertices - m, int)])
        qi = np.concatenate([np.arange(q), np.zeros(count - q, int)])
        pick = np.ix_(qi, vi)
        return Polygons(*(getattr(self, f)[pick] for f in _FIELDS))

    def placed(self, p: np.ndarray, phi: np.ndarray) -> Polygons:
        """These polygons (in a moving frame) at n poses: CoM ``p`` (n, 2) [m], angle ``phi`` (n,) [rad]; arrays (n, q, m, ...)."""
        c, s = np.cos(phi)[:, None, None], np.sin(phi)[:, None, None]
        px, py = p[:, 0][:, None, None], p[:, 1][:, None, None]

        def move(v):
            x, y = v[None, ..., 0], v[None, ..., 1]
            return np.stack([c * x - s * y + px, s * x + c * y + py], axis=-1)

        return Polygons.from_edges(move(self.start), move(self.end))


_FIELDS = ("start", "end", "edge", "length2", "normal", "offset")


def stack(sets) -> Polygons:
    """Several unions, padded to one shape and stacked: arrays (b, q, m, ...)."""
    m = max(s.vertices for s in sets)
    q = max(s.count for s in sets)
    padded = [s.padded(m, q) for s in sets]
    return Polygons(*(np.stack([getattr(s, f) for s in padded]) for f in _FIELDS))


def signed_distances(P: Polygons, Q: Polygons) -> np.ndarray:
    """Signed distance between two unions of convex polygons at n instants, the smallest over every piece pair.

    Parameters
    ----------
    P : arrays (n, p, k, ...) — the moving union placed at n instants (:meth:`Polygons.placed`).
    Q : arrays (n, q, m, ...) — the union each instant is measured against.

    Returns
    -------
    (n,) float, m — the Euclidean distance when apart, minus the penetration depth when overlapping.
    """
    # axes (n, p, q, k, m)
    px, py = P.start[:, :, None, :, None, 0], P.start[:, :, None, :, None, 1]
    pnx, pny = P.normal[:, :, None, :, None, 0], P.normal[:, :, None, :, None, 1]
    pex, pey = P.edge[:, :, None, :, None, 0], P.edge[:, :, None, :, None, 1]
    qx, qy = Q.start[:, None, :, None, :, 0], Q.start[:, None, :, None, :, 1]
    qnx, qny = Q.normal[:, None, :, None, :, 0], Q.normal[:, None, :, None, :, 1]
    qex, qey = Q.edge[:, None, :, None, :, 0], Q.edge[:, None, :, None, :, 1]
    # separating axes: Q's edge normals (P's vertices beyond each), then P's
    gap_q = ((px * qnx + py * qny).min(axis=3) - Q.offset[:, None, :, :]).max(axis=3)
    gap_p = ((qx * pnx + qy * pny).min(axis=4) - P.offset[:, :, None, :]).max(axis=3)
    sat = np.maximum(gap_q, gap_p)  # (n, p, q)
    # vertices of P to edges of Q
    xx, xy = px - qx, py - qy
    s = np.clip((xx * qex + xy * qey) / Q.length2[:, None, :, None, :], 0.0, 1.0)
    dx, dy = xx - s * qex, xy - s * qey
    d1 = (dx * dx + dy * dy).min(axis=(3, 4))
    # vertices of Q to edges of P
    yx, yy = qx - px, qy - py
    s = np.clip((yx * pex + yy * pey) / P.length2[:, :, None, :, None], 0.0, 1.0)
    dx, dy = yx - s * pex, yy - s * pey
    d2 = (dx * dx + dy * dy).min(axis=(3, 4))
    out = np.where(sat > 0.0, np.sqrt(np.minimum(d1, d2)), sat)
    return out.min(axis=(1, 2))

"""How the plant represents a part: collision shapes from its convex pieces, where the stoppers go, the markers.

A moving concave mesh collides in PyBullet as its convex hull, so a part is
built from its convex pieces — the same pieces the compiler sweeps
(:mod:`cell.task.files.pieces`, carried by :class:`~cell.sim.spec.PartBody`):
boxes as PyBullet boxes, other pieces as convex meshes with no collision
margin (PyBullet pads a convex mesh by 1 mm by default: a hull part would
sit 1 mm high and reach 1 mm into the stopper 0.1 mm from it, which then
shoots it off the plate), several pieces as one compound shape loaded from an
OBJ with one object per piece (PyBullet makes each object a hull; it takes
vertices from Python for one hull only).
"""

from __future__ import annotations

import atexit
import hashlib
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cell.task.files import box_union as _exact
from cell.task.files.box_union import winding_number  # noqa: F401  (here since issue 13; now in the files layer)
from cell.task.files.decompose import convex_pieces

from .spec import PartBody


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the part frame P: ``center`` (3,) and ``half_extents`` (3,), m."""

    center: np.ndarray
    half_extents: np.ndarray


def box_union(vertices, faces) -> list[Box] | None:
    """The mesh as disjoint axis-aligned :class:`Box` es, or None (:func:`cell.task.files.box_union.box_union`)."""
    boxes = _exact.box_union(vertices, faces)
    if boxes is None:
        return None
    return [Box(center=0.5 * (lo + hi), half_extents=0.5 * (hi - lo)) for lo, hi in boxes]


def pieces_of(part: PartBody) -> tuple[tuple[np.ndarray, ...], bool]:
    """(convex pieces (n_i, 3) in P [m], whether every one is an axis-aligned box) of the part."""
    if part.pieces is not None:
        return tuple(np.asarray(p, float) for p in part.pieces), part.pieces_are_boxes
    import trimesh

    decomposed = convex_pieces(trimesh.Trimesh(part.vertices, part.faces, process=False))
    return decomposed.vertices, decomposed.boxes


CONTACT_STRIPS = 4  # a hull piece is cut into this many strips along the arm (and in two across it)


def collision_pieces(part: PartBody) -> tuple[str, list]:
    """The plant's collision representation of a part, in P.

    Returns ``("boxes", [Box, ...])`` when every piece is an axis-aligned box, else ``("hulls", [(n, 3)
    vertices, ...])``: the pieces cut by planes across the arm (u) and along it (w) into strips
    (:func:`contact_cuts`) — the same solid, cut where PyBullet needs it: between a convex mesh and a
    box it keeps one or two contact points, which flicker from end to end of a part resting on the
    plate (a wedge's spin at release varied by ±0.18 rad/s, 10° at a nest); a piece per strip
    carries its own point (±0.01–0.06 rad/s).
    """
    pieces, boxes = pieces_of(part)
    if boxes:
        out = []
        for p in pieces:
            lo, hi = p.min(axis=0), p.max(axis=0)
            out.append(Box(center=0.5 * (lo + hi), half_extents=0.5 * (hi - lo)))
        return "boxes", out
    for normal, offset in contact_cuts(part):
        pieces = [q for p in pieces for q in cut_convex(p, normal, offset)]
    return "hulls", list(pieces)


def contact_cuts(part: PartBody) -> list[tuple[np.ndarray, float]]:
    """Planes (normal in P, offset) that cut the resting face into strips: across u at even steps from B to A,
    and along w through the CoM."""
    u, w = part.R_AP[0], part.R_AP[2]  # the arm's u and w axes, written in P
    r = part.resting
    cuts = [(w, float(w @ part.com))]
    cuts += [(u, float(u @ part.com + f)) for f in np.linspace(-r.l_B, r.l_A, CONTACT_STRIPS + 1)[1:-1]]
    return cuts


def cut_convex(piece: np.ndarray, normal: np.ndarray, offset: float) -> list[np.ndarray]:
    """A convex piece (its vertices, (n, 3)) cut by the plane normal · x = offset: its one or two sides' vertices."""
    from scipy.spatial import ConvexHull

    v = np.asarray(piece, float)
    s = v @ normal - offset
    size = float(np.ptp(v, axis=0).max())
    if s.min() >= -1e-9 * size or s.max() <= 1e-9 * size:
        return [v]  # the plane misses it
    hull = ConvexHull(v)
    e = np.vstack([hull.simplices[:, [0, 1]], hull.simplices[:, [1, 2]], hull.simplices[:, [2, 0]]])
    a, b = e[:, 0], e[:, 1]
    crossing = s[a] * s[b] < 0
    t = s[a][crossing] / (s[a][crossing] - s[b][crossing])
    on_plane = v[a][crossing] + t[:, None] * (v[b][crossing] - v[a][crossing])
    out = []
    for side in (s > 0, s < 0):
        q = np.vstack([v[side], on_plane])
        try:
            out.append(q[ConvexHull(q).vertices])
        except Exception:  # a sliver qhull cannot span: too thin to carry a contact
            continue
    return out or [v]


_OBJ_DIR: Path | None = None


def pieces_obj(pieces, com) -> str:
    """An OBJ file (one object per convex piece, about the CoM) for PyBullet to load as a compound of hulls.

    Named by its content, in a folder of this process removed at exit: PyBullet may cache a file by name.
    """
    global _OBJ_DIR
    lines = []
    base = 1
    from scipy.spatial import ConvexHull

    for k, piece in enumerate(pieces):
        v = np.asarray(piece, float) - com
        hull = ConvexHull(v)
        lines.append(f"o piece{k}")
        lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in v.tolist()]  # tolist: Python floats, whose repr is exact
        lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in hull.simplices]
        base += len(v)
    text = "\n".join(lines) + "\n"
    if _OBJ_DIR is None:
        _OBJ_DIR = Path(tempfile.mkdtemp(prefix="cell-pieces-"))
        atexit.register(shutil.rmtree, _OBJ_DIR, True)
    path = _OBJ_DIR / f"{hashlib.sha256(text.encode()).hexdigest()[:20]}.obj"
    if not path.exists():
        tmp = path.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return str(path)


def stopper_reach(part: PartBody, band: float) -> tuple[float, float]:
    """(u_min, u_max) [m] of the part about its CoM along the arm, within ``band`` above the plate.

    The stoppers stand beside the part up to their height: a part that overhangs its resting face (a hexagonal
    prism on a side, a chamfered block) must find them beside its widest point in that band, not at A and B.
    """
    pieces, _ = pieces_of(part)
    v_plate = -part.resting.height
    lo, hi = np.inf, -np.inf
    from scipy.spatial import ConvexHull

    for piece in pieces:
        a = (part.R_AP @ (np.asarray(piece, float) - part.com).T).T  # (u, v, w) about the CoM
        if a[:, 1].min() > v_plate + band:
            continue
        hull = ConvexHull(a)
        pts = [a[(a[:, 1] >= v_plate - 1e-12) & (a[:, 1] <= v_plate + band)]]
        edges = np.vstack([hull.simplices[:, [0, 1]], hull.simplices[:, [1, 2]], hull.simplices[:, [2, 0]]])
        p, q = a[edges[:, 0]], a[edges[:, 1]]
        for level in (v_plate, v_plate + band):  # where the hull's edges cross the band's two planes
            dv = q[:, 1] - p[:, 1]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (level - p[:, 1]) / dv
            cross = (dv != 0) & (t >= 0) & (t <= 1)
            pts.append(p[cross] + t[cross, None] * (q[cross] - p[cross]))
        pts = np.vstack(pts)
        if len(pts):
            lo, hi = min(lo, float(pts[:, 0].min())), max(hi, float(pts[:, 0].max()))
    return min(lo, -part.resting.l_B), max(hi, part.resting.l_A)


def marker_positions(part: PartBody) -> np.ndarray:
    """(k, 3) markers in P [m]: the part file's, or the hull corners of the face seen by the camera.

    The camera looks at the throwing plane from world −y, i.e. along −w of the
    arm frame: the default markers are the corners of the part with the largest
    w in its resting pose (the face nearest the camera).
    """
    if part.markers is not None:
        return np.asarray(part.markers, float)
    from scipy.spatial import ConvexHull

    hull = part.vertices[ConvexHull(part.vertices).vertices]
    w = (part.R_AP @ (hull - part.com).T)[2]
    front = hull[w >= w.max() - 1e-6]
    # a stable order: by angle about the face's centre in the (u, v) plane
    uv = (part.R_AP @ (front - part.com).T)[:2].T
    order = np.argsort(np.arctan2(*(uv - uv.mean(axis=0)).T[::-1]))
    return front[order]


def markers_uv(part: PartBody) -> np.ndarray:
    """(k, 2) marker coordinates [m] in the part's u–v frame, relative to its centre of mass."""
    return (part.R_AP @ (marker_positions(part) - part.com).T)[:2].T

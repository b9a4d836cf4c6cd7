"""The clearance kernel's alternatives, measured on one workload (``tools/bench_compile.py --kernels``).

The workload is what one round of the sweep asks for in the sorting demo: the block (one 60 × 15 mm
piece) at n instants of a flight against a pallet of five rectangles, some instants overlapping, some
near-touching, most apart. Each alternative gives the signed distance (n,) [m]; the table says how long
one call takes, whether the numbers agree with the reference (the one-pair code the project had, kept in
``tests/clearance_reference.py``), and what it cannot do.

* reference  — one polygon pair at a time, numpy (the code before issue 14)
* numpy      — :func:`cell.task.geometry.polygons.signed_distances`, every pair at every instant in one batch (ours)
* numba      — the same formula as loops compiled by numba (``@njit``; its compile time is shown apart)
* shapely 2  — ``shapely.distance`` on arrays of polygons (vectorised GEOS): Euclidean distance only, 0 when
               overlapping (no penetration depth)
* coal       — ``coal.distance`` (GJK/EPA) between boxes extruded 1 m out of the plane, one query per pair and
               instant from Python: signed
* python-fcl — ``fcl.distance`` likewise (signed distance requested)
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def workload(n: int = 32, seed: int = 3):
    """(part pieces, body pieces, p (n, 2), φ (n,)): the block flying past and into a pallet."""
    from cell.task.geometry.planar import rectangle

    block = (rectangle(-0.03, 0.03, -0.0075, 0.0075),)
    pallet = (rectangle(0.0, 0.1, 0.0, 0.01), rectangle(0.0, 0.01, 0.01, 0.05), rectangle(0.09, 0.1, 0.01, 0.05),
              rectangle(0.03, 0.04, 0.01, 0.03), rectangle(0.06, 0.07, 0.01, 0.03))
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)
    p = np.stack([0.05 + 0.2 * (t - 0.5), 0.03 + 0.12 * (t - 0.5) ** 2 * 4 - 0.01], axis=1) + rng.normal(0, 0.002, (n, 2))
    phi = 0.3 + 2.0 * t
    return block, pallet, p, phi


def _reference(part, body, p, phi):
    sys.path.insert(0, str(ROOT / "tests"))
    import clearance_reference as ref

    out = np.full(len(p), np.inf)
    for piece in part:
        placed = ref.place(piece, p, phi)
        for q in body:
            out = np.minimum(out, ref.signed_distance(placed, q))
    return out


def _numpy(part, body, p, phi):
    from cell.task.geometry.polygons import Polygons, signed_distances

    P, Qn = Polygons.of(part), Polygons.of(body).repeated(len(p))

    def call():
        return signed_distances(P.placed(p, phi), Qn)
    return call


def _numba_kernel():
    import numba

    @numba.njit(cache=False, fastmath=False)
    def kernel(part, part_n, body, body_n, p, phi):  # part (P, K, 2) with counts part_n (P,), body likewise
        n = p.shape[0]
        out = np.full(n, np.inf)
        for i in range(n):
            c, s = np.cos(phi[i]), np.sin(phi[i])
            for a in range(part.shape[0]):
                k = part_n[a]
                X = np.empty((k, 2))
                for v in range(k):
                    X[v, 0] = c * part[a, v, 0] - s * part[a, v, 1] + p[i, 0]
                    X[v, 1] = s * part[a, v, 0] + c * part[a, v, 1] + p[i, 1]
                for b in range(body.shape[0]):
                    m = body_n[b]
                    Y = body[b]
                    sat = -np.inf
                    for (U, nu, V, nv) in ((Y, m, X, k), (X, k, Y, m)):  # normals of U, vertices of V
                        for e in range(nu):
                            ex = U[(e + 1) % nu, 0] - U[e, 0]
                            ey = U[(e + 1) % nu, 1] - U[e, 1]
                            ln = np.sqrt(ey * ey + ex * ex)
                            nx, ny = ey / ln, -ex / ln
                            h = U[e, 0] * nx + U[e, 1] * ny
                            lo = np.inf
                            for v in range(nv):
                                lo = min(lo, V[v, 0] * nx + V[v, 1] * ny)
                            sat = max(sat, lo - h)
                    if sat <= 0.0:
                        out[i] = min(out[i], sat)
                        continue
                    best = np.inf
                    for (U, nu, V, nv) in ((Y, m, X, k), (X, k, Y, m)):  # vertices of V to edges of U
                        for e in range(nu):
                            ex = U[(e + 1) % nu, 0] - U[e, 0]
                            ey = U[(e + 1) % nu, 1] - U[e, 1]
                            l2 = ex * ex + ey * ey
                            for v in range(nv):
                                dx, dy = V[v, 0] - U[e, 0], V[v, 1] - U[e, 1]
                                t = min(max((dx * ex + dy * ey) / l2, 0.0), 1.0)
                                rx, ry = dx - t * ex, dy - t * ey
                                best = min(best, rx * rx + ry * ry)
                    out[i] = min(out[i], np.sqrt(best))
        return out
    return kernel


def _pack(pieces):
    m = max(len(q) for q in pieces)
    arr = np.zeros((len(pieces), m, 2))
    for i, q in enumerate(pieces):
        arr[i, : len(q)] = q
    return arr, np.array([len(q) for q in pieces], np.int64)


def _shapely(part, body, p, phi):
    import shapely

    from cell.task.geometry.clearance import place

    target = shapely.MultiPolygon([shapely.Polygon(q) for q in body])

    def call():
        placed = np.concatenate([place(np.asarray(piece), p, phi) for piece in part])  # (P n, k, 2)
        polys = shapely.polygons(placed)
        return shapely.distance(polys, target).reshape(len(part), len(p)).min(axis=0)
    return call


def _boxes(pieces):
    """(half sizes, centres) of axis-aligned rectangles in their own frame (the workload's pieces are all rectangles)."""
    lo, hi = np.array([q.min(axis=0) for q in pieces]), np.array([q.max(axis=0) for q in pieces])
    return hi - lo, 0.5 * (lo + hi)


def _coal(part, body, p, phi):
    import coal

    ps, pc = _boxes(part)
    bs, bc = _boxes(body)
    part_shapes = [coal.Box(sx, sy, 1.0) for sx, sy in ps]
    body_shapes = [coal.Box(sx, sy, 1.0) for sx, sy in bs]
    body_tf = []
    for c in bc:
        T = coal.Transform3s()
        T.setTranslation(np.array([c[0], c[1], 0.0]))
        body_tf.append(T)
    req = coal.DistanceRequest()

    def call():
        out = np.full(len(p), np.inf)
        for i in range(len(p)):
            c, s = np.cos(phi[i]), np.sin(phi[i])
            R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            for shape, centre in zip(part_shapes, pc):
                T = coal.Transform3s()
                T.setRotation(R)
                T.setTranslation(np.array([*(R[:2, :2] @ centre + p[i]), 0.0]))
                for bshape, btf in zip(body_shapes, body_tf):
                    out[i] = min(out[i], coal.distance(shape, T, bshape, btf, req, coal.DistanceResult()))
        return out
    return call


def _fcl(part, body, p, phi):
    import fcl

    ps, pc = _boxes(part)
    bs, bc = _boxes(body)
    body_objs = [fcl.CollisionObject(fcl.Box(sx, sy, 1.0), fcl.Transform(np.array([c[0], c[1], 0.0]))) for (sx, sy), c in zip(bs, bc)]
    part_objs = [fcl.CollisionObject(fcl.Box(sx, sy, 1.0), fcl.Transform()) for sx, sy in ps]
    req = fcl.DistanceRequest(enable_signed_distance=True)

    def call():
        out = np.full(len(p), np.inf)
        for i in range(len(p)):
            c, s = np.cos(phi[i]), np.sin(phi[i])
            R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            for obj, centre in zip(part_objs, pc):
                obj.setTransform(fcl.Transform(R, np.array([*(R[:2, :2] @ centre + p[i]), 0.0])))
                for b in body_objs:
                    out[i] = min(out[i], fcl.distance(obj, b, req, fcl.DistanceResult()))
        return out
    return call


def _time(call, repeats: int = 200) -> float:
    call()
    best = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(repeats):
            call()
        best.append((time.perf_counter() - t) / repeats)
    return float(np.median(best))


def measure(n: int = 32) -> list[tuple[str, float | None, float | None, str]]:
    """[(name, µs per call, largest |difference| from the reference [m], note)]."""
    part, body, p, phi = workload(n)
    ref = _reference(part, body, p, phi)
    rows = [("reference (one pair at a time)", _time(lambda: _reference(part, body, p, phi), 20) * 1e6, 0.0,
             f"{int(np.sum(ref < 0))} of {n} instants overlapping, closest apart {np.min(ref[ref > 0]) * 1e3:.2f} mm")]
    call = _numpy(part, body, p, phi)
    rows.append(("numpy, batched (ours)", _time(call) * 1e6, float(np.max(np.abs(call() - ref))), "signed; no new dependency"))
    try:
        t = time.perf_counter()
        kernel = _numba_kernel()
        (P, Pn), (B, Bn) = _pack(part), _pack(body)
        kernel(P, Pn, B, Bn, p, phi)
        compile_s = time.perf_counter() - t
        got = kernel(P, Pn, B, Bn, p, phi)
        rows.append(("numba, loops", _time(lambda: kernel(P, Pn, B, Bn, p, phi)) * 1e6, float(np.max(np.abs(got - ref))),
                     f"signed; JIT compile {compile_s:.1f} s per process (or a disk cache), import of numba"))
    except ImportError as e:
        rows.append(("numba", None, None, f"not installed ({e})"))
    for name, make, note in (("shapely 2, vectorised", _shapely, "distance only: 0 when overlapping, no depth"),
                             ("coal (hpp-fcl), GJK/EPA", _coal, "signed; one Python call per pair and instant"),
                             ("python-fcl", _fcl, "signed; one Python call per pair and instant")):
        try:
            call = make(part, body, p, phi)
            got = call()
        except ImportError as e:
            rows.append((name, None, None, f"not installed ({e})"))
            continue
        diff = got - ref if name.startswith("shapely") is False else got - np.maximum(ref, 0.0)
        rows.append((name, _time(call, 20) * 1e6, float(np.max(np.abs(diff))), note))
    return rows

"""The batched clearance geometry against the one-pair code it replaced (``tests/clearance_reference.py``).

The fast sweep runs every body in lockstep, every part piece against every body piece at every instant
in one array operation, and skips the pieces whose boxes cannot come closer than a nearer piece. None of
that may change a number: on random flights — many-piece bodies, far ones, ones that appear late, and
bodies placed a hair's breadth (0.1 µm to 1 mm) from the part at some instant — every certified distance,
sampled distance and time equals the reference's, and a flight certified clear is clear on a dense grid.
"""

from __future__ import annotations

import numpy as np
import pytest

import clearance_reference as ref
from cell.task.geometry.clearance import Body, Motion, signed_distance, static_distance, sweep
from cell.task.geometry.planar import convex_hull, rectangle

SAME = 1e-12  # m: the two compute the same formula; in practice they agree to the last bit


def polygon(rng, centre, size) -> np.ndarray:
    return convex_hull(centre + rng.uniform(-size, size, (rng.integers(3, 9), 2)))


def placed(piece, motion: Motion, t: float) -> np.ndarray:
    p, phi = motion.at(np.array([t]))
    return ref.place(np.asarray(piece, float), p, phi)[0]


def near_body(rng, pieces, motion: Motion, gap: float, name: str) -> Body:
    """A slab whose face the part grazes: ``gap`` beyond the farthest the part ever reaches along a random direction."""
    from scipy.optimize import minimize_scalar

    angle = rng.uniform(0, 2 * np.pi)
    n = np.array([np.cos(angle), np.sin(angle)])
    verts = np.concatenate(pieces)

    def reach(t):
        p, phi = motion.at(np.atleast_1d(t))
        c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
        x = c * verts[None, :, 0] - s * verts[None, :, 1] + p[:, :1]
        y = s * verts[None, :, 0] + c * verts[None, :, 1] + p[:, 1:]
        return (x * n[0] + y * n[1]).max(axis=1)

    t = np.linspace(0.0, motion.duration, 4001)
    k = int(np.argmax(reach(t)))
    lo, hi = t[max(k - 1, 0)], t[min(k + 1, t.size - 1)]
    best = minimize_scalar(lambda v: -reach(v)[0], bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    face = max(float(-best.fun), float(reach(t).max())) + gap
    tangent = np.array([-n[1], n[0]])
    corners = [face * n - tangent, face * n + tangent, (face + 0.02) * n + tangent, (face + 0.02) * n - tangent]
    return Body(name, (convex_hull(np.array(corners)),), 0.0)


def random_flight(rng):
    u = [rng.uniform(-0.5, 1.2), rng.uniform(2, 12), rng.uniform(0.1, 0.3), rng.uniform(0.1, 0.6)]
    motion = Motion.flight(u, 0.019, 9.81)
    pieces = tuple(polygon(rng, rng.uniform(-0.02, 0.02, 2), rng.uniform(0.005, 0.03)) for _ in range(rng.integers(1, 4)))
    return motion, pieces


def random_bodies(rng, motion, pieces):
    p, _ = motion.at(np.linspace(0, motion.duration, 7))
    bodies = []
    for i in range(rng.integers(2, 7)):
        centre = p[rng.integers(len(p))] + rng.normal(0, 0.05, 2)
        parts = tuple(polygon(rng, centre + rng.normal(0, 0.02, 2), rng.uniform(0.003, 0.03)) for _ in range(rng.integers(1, 6)))
        bodies.append(Body(f"b{i}", parts, float(rng.choice([0.0, 0.003])), after=float(rng.choice([0.0, 0.0, 0.3 * motion.duration]))))
    bodies.append(Body("far", (rectangle(5.0, 5.1, 5.0, 5.1),), 0.003))  # the broad phase's
    for gap in (1e-7, 1e-5, 1e-3):
        bodies.append(near_body(rng, pieces, motion, gap, f"near {gap:g}"))
    return bodies


def assert_same(fast, slow):
    assert [b.name for b in fast.bodies] == [b.name for b in slow.bodies]
    for a, b in zip(fast.bodies, slow.bodies):
        for field in ("distance", "sampled", "time"):
            x, y = getattr(a, field), getattr(b, field)
            assert (np.isnan(x) and np.isnan(y)) or abs(x - y) <= SAME, (a.name, field, x, y)


def test_the_batched_sweep_gives_the_reference_numbers_on_random_flights():
    rng = np.random.default_rng(14)
    touching = blocked = 0
    for _ in range(16):
        motion, pieces = random_flight(rng)
        bodies = random_bodies(rng, motion, pieces)
        for tol in (5e-5, 2e-4):
            fast, slow = sweep(pieces, motion, bodies, tol=tol), ref.sweep(pieces, motion, bodies, tol=tol)
            assert_same(fast, slow)
        touching += sum(0 <= b.sampled < 2e-3 for b in fast.bodies if b.name.startswith("near"))
        blocked += len(fast.blocking)
    assert touching >= 16 and blocked >= 10  # the cases include near-touching flights and real collisions


def test_a_flight_certified_clear_is_clear_between_samples():
    """Near-touching bodies: the certified distance never exceeds what a dense look (10,001 instants) finds."""
    rng = np.random.default_rng(3)
    for _ in range(12):
        motion, pieces = random_flight(rng)
        bodies = [near_body(rng, pieces, motion, gap, f"g{gap}") for gap in (1e-7, 1e-6, 1e-4)]
        report = sweep(pieces, motion, bodies)
        t = np.linspace(0.0, motion.duration, 10_001)
        p, phi = motion.at(t)
        for body, got in zip(bodies, report.bodies):
            dense = min(float(ref.signed_distance(ref.place(piece, p, phi), q).min()) for piece in pieces for q in body.pieces)
            assert got.distance <= dense + SAME


def test_signed_distance_and_static_distance_match_the_reference():
    rng = np.random.default_rng(5)
    for _ in range(200):
        P = polygon(rng, rng.uniform(-0.03, 0.03, 2), 0.03)
        Q = polygon(rng, rng.uniform(-0.03, 0.03, 2), 0.03)
        moving = np.stack([P + rng.normal(0, 0.01, 2) for _ in range(4)])
        assert np.allclose(signed_distance(moving, Q), ref.signed_distance(moving, Q), rtol=0, atol=SAME)
        more = [polygon(rng, rng.uniform(-0.05, 0.05, 2), 0.02) for _ in range(3)]
        assert static_distance([P, Q], more) == pytest.approx(ref.static_distance([P, Q], more), abs=SAME)

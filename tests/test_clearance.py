"""The flight clearance check: exact distances, never optimistic between samples, and the target's mouth."""

from __future__ import annotations

import numpy as np
import pytest

from cell.task.geometry.clearance import REL_TOL, TOL_M, Body, Motion, signed_distance, static_distance, sweep
from cell.task.geometry.planar import convex_hull, rectangle
from cell.task.geometry.scene import PalletBody, pallet_body
from cell.task.files.schema_cell import Pallet

# --------------------------------------------------------------------------- an independent signed distance


def _point_segment(p, a, b) -> float:
    ab = b - a
    t = min(max(float(np.dot(p - a, ab) / np.dot(ab, ab)), 0.0), 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def _inside(p, poly) -> bool:
    n = len(poly)
    return all((poly[(i + 1) % n][0] - poly[i][0]) * (p[1] - poly[i][1])
               - (poly[(i + 1) % n][1] - poly[i][1]) * (p[0] - poly[i][0]) >= 0 for i in range(n))


def _segments_cross(a, b, c, d) -> bool:
    def orient(p, q, r):
        return np.sign((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))
    return orient(a, b, c) != orient(a, b, d) and orient(c, d, a) != orient(c, d, b)


def reference_sd(P, Q) -> float:
    """Loops, not the vectorised code: distance when apart, minus the smallest overlap along any edge normal when not."""
    edges = [(P[i], P[(i + 1) % len(P)]) for i in range(len(P))], [(Q[i], Q[(i + 1) % len(Q)]) for i in range(len(Q))]
    touching = any(_inside(p, Q) for p in P) or any(_inside(q, P) for q in Q) or any(
        _segments_cross(a, b, c, d) for a, b in edges[0] for c, d in edges[1])
    if not touching:
        return min(min(_point_segment(p, c, d) for p in P for c, d in edges[1]),
                   min(_point_segment(q, a, b) for q in Q for a, b in edges[0]))
    depth = np.inf
    for a, b in edges[0] + edges[1]:
        n = np.array([b[1] - a[1], a[0] - b[0]]) / np.linalg.norm(b - a)
        overlap = min(max(P @ n) - min(Q @ n), max(Q @ n) - min(P @ n))
        depth = min(depth, overlap)
    return -float(depth)


def random_polygon(rng, centre, size) -> np.ndarray:
    return convex_hull(centre + rng.uniform(-size, size, (rng.integers(3, 9), 2)))


def test_signed_distance_matches_the_reference():
    rng = np.random.default_rng(7)
    apart = inside = 0
    for _ in range(300):
        P = random_polygon(rng, rng.uniform(-0.05, 0.05, 2), 0.03)
        Q = random_polygon(rng, rng.uniform(-0.05, 0.05, 2), 0.03)
        got = float(signed_distance(P[None], Q)[0])
        assert got == pytest.approx(reference_sd(P, Q), abs=1e-12)
        apart += got > 0
        inside += got < 0
    assert apart > 50 and inside > 50


# --------------------------------------------------------------------------- the sweep against brute force


def random_case(rng):
    u = [rng.uniform(-0.5, 1.0), rng.uniform(3, 12), rng.uniform(0.1, 0.3), rng.uniform(0.1, 0.5)]
    motion = Motion.flight(u, 0.019, 9.81)
    pieces = (random_polygon(rng, np.zeros(2), 0.03), random_polygon(rng, np.array([0.02, 0.0]), 0.015))
    p, _ = motion.at(np.array([motion.duration * rng.uniform(0.1, 0.95)]))
    bodies = [Body(f"b{i}", (random_polygon(rng, p[0] + rng.normal(0, 0.04, 2), 0.02),), rng.choice([0.0, 0.003]))
              for i in range(3)]
    return pieces, motion, bodies


def brute(pieces, motion, body, samples):
    """The smallest signed distance on a dense uniform grid of instants, and how far the truth can lie below it."""
    t = np.linspace(0.0, motion.duration, samples)
    p, phi = motion.at(t)
    c, s = np.cos(phi)[:, None, None], np.sin(phi)[:, None, None]
    best = np.inf
    for piece in pieces:
        placed = np.concatenate([c * piece[None, :, :1] - s * piece[None, :, 1:],
                                 s * piece[None, :, :1] + c * piece[None, :, 1:]], axis=2) + p[:, None, :]
        best = min(best, min(float(signed_distance(placed, q).min()) for q in body.pieces))
    rho = max(np.linalg.norm(pc, axis=1).max() for pc in pieces)
    speed = max(np.linalg.norm(motion.velocity(t[[0, -1]]), axis=1)) + abs(motion.omega) * rho
    return best, 0.5 * (t[1] - t[0]) * speed


@pytest.mark.slow
def test_sweep_agrees_with_dense_sampling_on_random_flights():
    rng = np.random.default_rng(11)
    hits = 0
    for _ in range(16):
        pieces, motion, bodies = random_case(rng)
        report = sweep(pieces, motion, bodies)
        for body, got in zip(bodies, report.bodies):
            dense, dense_err = brute(pieces, motion, body, 8001)
            assert got.distance <= dense + 1e-12  # certified: never above what any sample shows
            sampled_slack = got.sampled - got.required  # the far-body tolerance grows with the slack seen
            tol = max(TOL_M, REL_TOL * sampled_slack) if sampled_slack > 50 * TOL_M else TOL_M
            assert dense - got.distance <= tol + dense_err + 1e-12  # and close to it
            assert got.distance <= got.sampled <= got.distance + tol + 1e-12
            hits += got.distance < 0
    assert hits >= 3  # the cases include real collisions


def test_a_sliver_between_samples_is_not_missed():
    """A 0.2 mm sheet across the path of a 4 mm part: 64 evenly spaced looks miss it, the certified sweep cannot."""
    motion = Motion((0.0, 0.0), (10.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.05)  # 0.5 m along x in 50 ms, not turning
    part = (rectangle(-0.002, 0.002, -0.002, 0.002),)
    t = np.linspace(0, motion.duration, 64)
    x_gap = 10.0 * 0.5 * (t[20] + t[21])  # the sheet stands halfway between two looks
    sheet = Body("sheet", (rectangle(x_gap - 1e-4, x_gap + 1e-4, -0.05, 0.05),), 0.0)
    looks = [static_distance([part[0] + [10.0 * ti, 0.0]], sheet.pieces) for ti in t]
    assert min(looks) > 0.001  # sampling says clear by more than a millimetre
    got = sweep(part, motion, [sheet]).bodies[0]
    assert got.distance < 0 and got.sampled < 0 and abs(10.0 * got.time - x_gap) < 0.0021


def test_a_spinning_part_sweeps_its_corners():
    """Pure rotation of a 60 × 30 mm block about its CoM: the corners reach √(30² + 15²) mm."""
    motion = Motion((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), 0.0, 10.0, 0.5)
    part = (rectangle(-0.03, 0.03, -0.015, 0.015),)
    r = np.hypot(0.03, 0.015)
    wall = Body("wall", (rectangle(r + 0.002, r + 0.01, -0.05, 0.05),), 0.0)
    got = sweep(part, motion, [wall]).bodies[0]
    assert got.distance == pytest.approx(0.002, abs=TOL_M) and got.distance <= 0.002 + 1e-12


# --------------------------------------------------------------------------- the target nest, within its mouth


def pallet(pocket_mm=(40.0, 10.0)) -> PalletBody:
    return pallet_body(Pallet.model_validate({
        "name": "p", "pose": {"x_mm": 0, "y_mm": 0, "angle_deg": 0},
        "nests": {"count": 2, "pitch_mm": 60, "pocket": {"width_mm": pocket_mm[0], "depth_mm": pocket_mm[1]},
                  "holds": {"down": "-z", "along": "+x"}}}))


def test_split_keeps_the_pallet_whole():
    pb, margin = pallet(), 0.003
    rest, pocket = pb.split(0, margin)
    area = sum(np.prod(np.ptp(r, axis=0)) for r in pb.body(margin).pieces)
    assert sum(np.prod(np.ptp(r, axis=0)) for r in rest.pieces + pocket.pieces) == pytest.approx(area, rel=1e-12)
    assert pocket.required == 0.0 and pocket.kind == "pocket" and rest.required == margin and rest.kind == "target"
    x0, x1, y0, y1 = pb.cavities[0]
    for piece in pocket.pieces:  # the liner lies within the margin of the pocket
        assert piece[:, 0].min() >= x0 - margin - 1e-12 and piece[:, 0].max() <= x1 + margin + 1e-12
        assert piece[:, 1].min() >= y0 - margin - 1e-12
    cavity = rectangle(x0, x1, y0, y1)
    assert static_distance([cavity], rest.pieces) == pytest.approx(margin, abs=1e-12)


def test_the_target_counts_only_outside_its_mouth():
    """A 30 mm part dropped straight into a 40 mm pocket: blocked if the pallet were an obstacle, clear as its target."""
    pb, margin = pallet(), 0.003
    part = (rectangle(-0.015, 0.015, -0.01, 0.01),)
    x_c = 0.5 * (pb.cavities[0][0] + pb.cavities[0][1])
    down = Motion((x_c, 0.2), (0.0, -1.0), (0.0, 0.0), 0.0, 0.0, 0.199)  # ends with the part 1 mm above the floor
    as_obstacle = sweep(part, down, [pb.body(margin)])
    assert not as_obstacle.clear
    rest, pocket = pb.split(0, margin)
    as_target = sweep(part, down, [rest, pocket])
    liner = next(b for b in as_target.bodies if b.kind == "pocket")
    assert as_target.clear and liner.name == "p[0] pocket"
    assert 0.001 - TOL_M <= liner.distance <= 0.001 + 1e-12  # it ends 1 mm above the floor
    # 4.5 mm off centre it passes 0.5 mm from the pocket's wall: inside the mouth only contact counts
    near = sweep(part, Motion((x_c + 0.0045, 0.2), (0.0, -1.0), (0.0, 0.0), 0.0, 0.0, 0.199), [rest, pocket])
    liner = next(b for b in near.bodies if b.kind == "pocket")
    assert near.clear and 0.0005 - TOL_M <= liner.distance <= 0.0005 + 1e-12
    # 6 mm off centre it hits the wall on the way in
    hit = sweep(part, Motion((x_c + 0.006, 0.2), (0.0, -1.0), (0.0, 0.0), 0.0, 0.0, 0.199), [rest, pocket])
    assert not hit.clear and "p[0] pocket" in {b.name for b in hit.blocking}
    # the neighbouring nest is no part of the target's mouth: it keeps the full margin
    other = pb.split(1, margin)
    assert not sweep(part, down, [b for b in other if b is not None]).clear


@pytest.mark.slow
def test_the_broad_phase_bound_never_exceeds_the_certified_distance():
    """Far bodies are not sampled; the bound reported for them must still be a lower bound on the true distance."""
    from cell.task.geometry.clearance import FAR_M

    rng = np.random.default_rng(5)
    culled = 0
    for _ in range(40):
        pieces, motion, _ = random_case(rng)
        p, _ = motion.at(np.array([motion.duration * rng.uniform(0.0, 1.0)]))
        bodies = [Body(f"far{i}", (random_polygon(rng, p[0] + rng.normal(0, 0.15, 2), 0.03),), 0.003) for i in range(4)]
        report = sweep(pieces, motion, bodies)
        for body, got in zip(bodies, report.bodies):
            dense, dense_err = brute(pieces, motion, body, 4001)
            assert got.distance <= dense + 1e-12
            if np.isnan(got.sampled):  # culled: only when even the bound is far beyond the requirement
                culled += 1
                assert got.distance - got.required > FAR_M
    assert culled >= 20  # the cases exercise the broad phase


def test_a_body_that_appears_late_counts_only_from_then():
    """``after``: the braked arm is an obstacle only once it has stopped; the part touches it at release."""
    motion = Motion.flight([0.3, 9.0, 0.28, 0.3], 0.019, 9.81)
    pieces = (rectangle(-0.03, 0.03, -0.015, 0.015),)
    p, _ = motion.at(np.array([0.0]))
    there = (rectangle(p[0][0] - 0.05, p[0][0] + 0.05, p[0][1] - 0.05, p[0][1] + 0.05),)
    assert sweep(pieces, motion, [Body("b", there, 0.0)]).bodies[0].distance < 0
    late = sweep(pieces, motion, [Body("b", there, 0.0, after=0.05)]).bodies[0]
    assert late.distance > 0.02 and late.time >= 0.05  # gone 115 mm from where it started in 50 ms
    assert sweep(pieces, motion, [Body("b", there, 0.0, after=1.0)]).bodies == ()  # after the flight: not there

"""Task-layer geometry against analytic truth: generated shapes, planar frames, pallets, goals from nests."""

from __future__ import annotations

import itertools
import textwrap

import numpy as np
import pytest

from cell.task import CellInputError, R_AP, load_layout, load_part
from cell.task.geometry.layout_checks import reach_ratio
from cell.task.files.axes import AXES, axes_rotation
from cell.task.files.mesh import shape_mesh
from cell.task.files.schema import RestingPose, Shape
from cell.task.files.schema_cell import Placement
from cell.task.geometry.planar import Pose2, convex_hull, plane_angle, rot2, rot_z
from cell.task.geometry.scene import build_scene, goal_pose, held_in, placed_on
from cell.task.geometry.shapes import shape_pieces
from conftest import ROOT

MM = 1e-3


def rect_inertia(w, h, cx, cz):
    """Area moment of a w × h rectangle centred at (cx, cz) about the origin, and its area."""
    a = w * h
    return a * (w * w + h * h) / 12 + a * (cx * cx + cz * cz), a


def test_h_shape_mesh_and_pieces_match_the_letter():
    H = Shape.model_validate({"h": {"width_mm": 50, "height_mm": 50, "thickness_mm": 20, "leg_mm": 12, "bar_mm": 12}})
    mesh = shape_mesh(H)
    assert mesh.is_volume
    area = 2 * 12 * 50 + 26 * 12  # mm²
    assert mesh.volume == pytest.approx(area * 20 * MM**3, rel=1e-12)
    assert np.allclose(mesh.center_mass, 0, atol=1e-12)
    assert sum(np.prod(np.ptp(p, axis=0)) for p in shape_pieces(H)) == pytest.approx(mesh.volume, rel=1e-12)
    # the H standing on its legs: the moment of inertia about y (out of the letter) from the three rectangles
    part = load_part(ROOT / "parts/h_part.yaml")
    J = sum(rect_inertia(*r)[0] for r in [(12, 50, -19, 0), (26, 12, 0, 0), (12, 50, 19, 0)]) * 20 * 700 * 1e-15
    geo = part.geometry("upright")
    assert geo.inertia == pytest.approx(J, rel=1e-9) and part.mass == pytest.approx(area * 20 * 700e-9 * 1e-3 * 1e3, rel=1e-12)
    assert (geo.height, geo.l_A, geo.l_B) == pytest.approx((0.025, 0.025, 0.025), rel=1e-12)


def test_t_shape_centre_of_mass_and_resting_on_its_bar():
    part = load_part(ROOT / "parts/t_part.yaml")
    bar, stem = (50 * 12, 14.5 - 6), (18 * 17, -14.5 + 8.5)  # (area mm², centroid z mm) in the bounding-box frame
    z_com = (bar[0] * bar[1] + stem[0] * stem[1]) / (bar[0] + stem[0])
    assert np.allclose(part.mesh.center_mass * 1e3, [0, 0, z_com], atol=1e-9)
    geo = part.geometry("inverted")  # lying on the bar's top face (z = +14.5): the CoM is 14.5 − z_com above it
    assert geo.height == pytest.approx((14.5 - z_com) * MM, rel=1e-12)
    assert (geo.l_A, geo.l_B) == pytest.approx((0.025, 0.025), rel=1e-12)


@pytest.mark.parametrize("shape, message", [
    ({"h": {"width_mm": 50, "height_mm": 50, "thickness_mm": 20, "leg_mm": 25, "bar_mm": 12}}, "two legs must leave a gap"),
    ({"t": {"width_mm": 50, "height_mm": 29, "thickness_mm": 20, "bar_mm": 12, "stem_mm": 60}}, "must be < width_mm"),
    ({"box_mm": [1, 2, 3], "h": {"width_mm": 50, "height_mm": 50, "thickness_mm": 20, "leg_mm": 2, "bar_mm": 2}}, "give only one"),
])
def test_shape_rules(shape, message):
    with pytest.raises(Exception, match=message):
        Shape.model_validate(shape)


def test_axes_rotation_sends_the_named_axes_where_they_are_named_to():
    for down, along in itertools.product(AXES, AXES):
        if down[1] == along[1]:
            continue
        R = axes_rotation(down, along)  # R @ (a part axis in P) = that axis in F
        assert np.array_equal(R @ np.array(AXES[along]), [1.0, 0.0, 0.0])
        assert np.array_equal(R @ np.array(AXES[down]), [0.0, -1.0, 0.0])
        assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1)
        assert np.isclose(plane_angle(rot_z(0.7) @ R @ R.T), 0.7)


def test_pose2_composition_and_inverse():
    rng = np.random.default_rng(1)
    for _ in range(20):
        a, b = (Pose2(*rng.normal(size=2), rng.uniform(-4, 4)) for _ in range(2))
        p = rng.normal(size=(5, 2))
        assert np.allclose((a @ b).apply(p), a.apply(b.apply(p)))
        assert np.allclose((a @ a.inverse()).apply(p), p)
        assert np.allclose(a.apply(p), p @ rot2(a.angle).T + a.p)


def test_convex_hull_against_brute_force():
    rng = np.random.default_rng(2)
    for _ in range(20):
        pts = rng.normal(size=(30, 2))
        hull = convex_hull(pts)
        edges = np.roll(hull, -1, axis=0) - hull
        cross = edges[:, 0, None] * (pts[None, :, 1] - hull[:, None, 1]) - edges[:, 1, None] * (pts[None, :, 0] - hull[:, None, 0])
        assert (cross >= -1e-9).all()  # every point on the left of every edge: CCW and enclosing
        assert all(any(np.allclose(h, p) for p in pts) for h in hull)


def test_paper_cell_nests_give_the_goals_in_their_comments():
    scene = build_scene(load_layout())
    block = load_part()
    flat = R_AP(block.pose("flat"))
    goals = {n.name: goal_pose(held_in(block, n, n.name), flat) for n in scene.nests}
    expected = {"pallet_A[0]": (0.0, 0.4, 150), "pallet_B[0]": (-0.3, 0.19, 205), "pallet_C[0]": (-0.48, 0.14, 225)}
    for name, (x, y, phi) in expected.items():
        gx, gy, gphi = goals[name]
        assert (gx, gy) == pytest.approx((x, y), abs=2e-5)
        assert np.isclose(np.cos(gphi - np.radians(phi)), 1.0)
    # held: centred across the mouth, 1 mm above the floor, the +x end first: the block's hull touches nothing
    for nest in scene.nests:
        held = held_in(block, nest, nest.name)
        local = np.vstack([nest.X_WN.inverse().apply(p) for p in held.pieces])
        assert local[:, 0].min() == pytest.approx(-local[:, 0].max(), abs=1e-12)
        assert local[:, 1].min() == pytest.approx(-nest.depth + 1e-3, abs=1e-12)
        assert local[:, 0].max() - local[:, 0].min() == pytest.approx(0.030, abs=1e-12)


def test_resting_pose_changes_phi_not_the_place():
    """The same nest, the block arriving upside down (turned 180° in the plane): φ differs by π, the CoM does not."""
    part = load_part(ROOT / "parts/block.yaml")
    both = part.data.model_copy(update={"resting_poses": (
        RestingPose(name="flat", down="-z", outward="+x"), RestingPose(name="upside_down", down="+z", outward="-x"),
        RestingPose(name="on_side", down="-y", outward="+x"))})
    scene = build_scene(load_layout())
    nest = scene.nests[0]
    held = held_in(part, nest, "n")
    a = goal_pose(held, R_AP(both.resting_poses[0]))
    b = goal_pose(held, R_AP(both.resting_poses[1]))
    assert a[:2] == pytest.approx(b[:2], abs=1e-12)
    assert np.isclose(np.cos(b[2] - a[2]), -1.0)
    assert goal_pose(held, R_AP(both.resting_poses[2])) is None  # it would have to turn over


def test_mate_pose_chains_through_frames():
    scene = build_scene(load_layout())
    t_fix = scene.fixture("inverted_t")
    H = load_part(ROOT / "parts/h_part.yaml")
    h = placed_on(H, t_fix.X_WF, Placement(x_mm=0, y_mm=23.5, down="-z", along="+x"), "h")
    assert h.com == pytest.approx([0.42, 0.0235], abs=1e-12)
    # the H's legs stand 1 mm above the fixture's bar, 4 mm beside its stem
    t_top = max(p[:, 1].max() for p in t_fix.pieces)
    assert t_top == pytest.approx(0.0145, abs=1e-12)
    legs = [p for p in h.pieces if np.ptp(p[:, 1]) > 0.04]
    assert min(p[:, 1].min() for p in legs) == pytest.approx(-0.0015, abs=1e-12)
    stem = [p for p in t_fix.pieces if np.ptp(p[:, 0]) < 0.02][0]
    gaps = [stem[:, 0].min() - legs[0][:, 0].max(), legs[1][:, 0].min() - stem[:, 0].max()]
    assert gaps == pytest.approx([0.004, 0.004], abs=1e-12)


def test_reach_ratio_is_one_on_the_envelope():
    layout = load_layout()
    assert reach_ratio(layout, (0.0, 0.4)) < 0.8  # the paper's goal: well within reach
    assert reach_ratio(layout, (-1.5, 2.5)) > 1.5
    assert reach_ratio(layout, (0.0, -3.0)) == pytest.approx(np.inf) or reach_ratio(layout, (0.0, -3.0)) < 1.2
    # the highest point any throw reaches straight above the pivot: the ratio crosses 1 there
    heights = np.linspace(0.5, 1.3, 81)
    ratios = np.array([reach_ratio(layout, (0.0, h)) for h in heights])
    assert (np.diff(ratios) > 0).all() and ratios[0] < 1 < ratios[-1]


def test_layout_rejects_overlaps_and_duplicate_names(tmp_path, monkeypatch):
    base = (ROOT / "tests/broken/negative_size.yaml").read_text().split("pallets:")[0]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "layouts").mkdir()
    (tmp_path / "layouts/l.yaml").write_text(base + textwrap.dedent("""\
        pallets:
          - {name: a, pose: {x_mm: 0, y_mm: 420, angle_deg: 0}, nests: {pocket: {width_mm: 40, depth_mm: 10}, holds: {down: -z, along: +x}}}
          - {name: a, pose: {x_mm: 10, y_mm: 425, angle_deg: 0}, nests: {pocket: {width_mm: 40, depth_mm: 10}, holds: {down: -z, along: +x}}}
        obstacles:
          - {name: post, size_mm: [20, 20], pose: {x_mm: -400, y_mm: 0}}
        """))
    with pytest.raises(CellInputError) as info:
        load_layout("layouts/l.yaml")
    assert info.value.errors == [
        "layouts/l.yaml:13:6: pallets[1].name: duplicate name 'a' (also pallets[0])",
        "layouts/l.yaml:13:15: pallets[1].pose: a overlaps a (by 5.0 mm)",  # the wall of one in the floor of the other
    ]

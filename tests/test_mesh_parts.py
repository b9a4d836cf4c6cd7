"""Parts from any mesh (issue 15): what `cell validate` accepts, the plant throws, and both see the same shape.

The generated set (``tools/mesh_shapes.py``: prisms of 3–8 sides, a wedge, an L, a U, an H, a T, a chamfered
block, a chamfered bracket, a V-block, a hexagonal nut, and the shapes a plate cannot hold in the pose asked for)
is written as STL files and part files, as a user would bring them. Truth: the nominal model's own equations on
the plant's actual motion, PyBullet's contact forces, exact geometry (winding numbers, point–triangle distances).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import mesh_set  # puts tools/ on the path
import grasp_agreement  # noqa: E402,I001  (tools/)
from cell.sim.settings import part_body
from cell.task import load_layout, load_part
from cell.task.files.errors import CellInputError
from conftest import ROOT, run_cli


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    """A project folder holding every shape of the generated set as a part file (parts/<name>.yaml)."""
    root = tmp_path_factory.mktemp("mesh_set")
    (root / "layouts").mkdir()
    for g in mesh_set.GENERATED:
        mesh_set.write_part(root, g)
    return root


# --------------------------------------------------------------------------- what validate refuses, and why


@pytest.mark.parametrize("g", mesh_set.REFUSED, ids=lambda g: g.name)
def test_a_part_no_plate_holds_is_refused_in_one_line_naming_the_pose(project, capsys, monkeypatch, g):
    monkeypatch.chdir(project)
    code, out, err = run_cli(capsys, "validate", f"parts/{g.name}.yaml")
    assert code == 2
    (first,) = out.splitlines()  # one line
    assert first.startswith(f"parts/{g.name}.yaml:5:5: resting_poses[0]: pose 'rest': "), first
    assert g.refused in first and "the mesh rests on down " in first  # the reason, then the poses the mesh offers


def test_the_issue_reasons_are_the_models():
    """A cylinder on its side has no vertices A and B; a hexagonal prism on a corner has no face down."""
    from cell.model import resting_geometry
    from cell.task.files.axes import axes_rotation

    cylinder = mesh_set.mesh_shapes.cylinder(axis="y")
    cylinder.apply_scale(1e-3)
    with pytest.raises(ValueError, match=r"line contact across the arm \(no vertices A and B\)"):
        resting_geometry(cylinder, 0.03, axes_rotation("-z", "+x"))
    hexagon = mesh_set.mesh_shapes.regular_prism(6)
    hexagon.apply_scale(1e-3)
    with pytest.raises(ValueError, match="no face points down: it would rest on an edge"):
        resting_geometry(hexagon, 0.03, axes_rotation("-x", "+z"))
    geometry = resting_geometry(hexagon, 0.03, axes_rotation("-z", "+x"))  # on a side: A and B are its ends
    assert geometry.l_A == pytest.approx(0.010) and geometry.l_B == pytest.approx(0.010)
    assert geometry.height == pytest.approx(0.020 * np.cos(np.pi / 6))


def test_a_pose_named_by_its_face_normal(tmp_path):
    """The shipped wedge's second pose rests on its slope, named by the slope's normal to 4 digits."""
    part = load_part(ROOT / "parts" / "wedge.yaml")
    slope = part.pose("on_slope")
    normal = np.array(slope.down)
    face = np.array([22.0, 0.0, 60.0]) / np.hypot(22.0, 60.0)  # the slope falls 22 mm over 60 mm
    assert np.allclose(normal, face, atol=1e-12)  # snapped to the mesh's face, not as typed
    geometry = part.geometry("on_slope")
    assert geometry.l_A + geometry.l_B == pytest.approx(np.hypot(22.0, 60.0) * 1e-3)
    # a normal no face has: the poses the mesh offers, with their margins
    text = (ROOT / "parts" / "wedge.yaml").read_text().replace("[0.3443, 0, 0.9389]", "[-0.3443, 0, 0.9389]").replace(
        "[0.9389, 0, -0.3443]", "[0.9389, 0, 0.3443]")
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "wedge.obj").write_text((ROOT / "parts" / "meshes" / "wedge.obj").read_text())
    (tmp_path / "w.yaml").write_text(text)
    with pytest.raises(CellInputError) as info:
        load_part(tmp_path / "w.yaml")
    (line,) = info.value.errors
    assert line.startswith(f"{tmp_path / 'w.yaml'}:9:5: resting_poses[1]: pose 'on_slope': no face of the mesh has its "
                           "outward normal along [-0.3443, 0, 0.9389] (the nearest is 40.3° off)"), line
    assert "the mesh rests on down [0.3443, 0, 0.9389] (margin 15.0 mm" in line


@pytest.mark.parametrize("suffix", ["obj", "ply", "off", "glb"])
def test_every_mesh_format_gives_the_part_its_stl_gives(project, tmp_path, suffix):
    """The same wedge in each format trimesh writes: the same mass, resting geometry and pieces as from the STL."""
    import trimesh

    stl = load_part(project / "parts" / "wedge.yaml")
    (tmp_path / "meshes").mkdir()
    trimesh.load_mesh(project / "parts" / "meshes" / "wedge.stl").export(tmp_path / "meshes" / f"wedge.{suffix}")
    path = tmp_path / "w.yaml"
    path.write_text((project / "parts" / "wedge.yaml").read_text().replace("wedge.stl", f"wedge.{suffix}"))
    part = load_part(path)
    assert part.mass == pytest.approx(stl.mass, rel=1e-9)
    a, b = part.geometry("rest"), stl.geometry("rest")
    assert (a.l_A, a.l_B, a.height) == pytest.approx((b.l_A, b.l_B, b.height), abs=1e-9)
    assert part.pieces.method == stl.pieces.method == "hull"
    assert np.allclose(np.sort(part.pieces.vertices[0], axis=0), np.sort(stl.pieces.vertices[0], axis=0), atol=1e-9)


# --------------------------------------------------------------------------- the pieces: one shape for both


@pytest.mark.slow  # CoACD decomposes the bracket, the V-block and the nut (~4 s)
def test_every_accepted_part_has_pieces_that_contain_it_and_the_plant_builds_them(project):
    """The pieces contain the mesh (to the sweep's 50 µm), lie within 1 mm of it, and the plant's shapes are them."""
    from cell.sim.part import collision_pieces
    from cell.task.files.box_union import winding_number
    from cell.task.geometry.shapes import part_pieces

    rows = {}
    for g in mesh_set.ACCEPTED:
        part = load_part(project / "parts" / f"{g.name}.yaml")
        pieces = part.pieces
        e = pieces.error
        assert e.uncovered_m <= 5e-5 and e.hausdorff_m <= 1e-3 and abs(e.volume_excess) < 0.05, (g.name, pieces.describe())
        # independent check of containment: points inside the mesh (winding number) lie in some piece
        rng = np.random.default_rng(1)
        lo, hi = part.mesh.bounds
        pts = lo + (hi - lo) * rng.random((4000, 3))
        inside = pts[winding_number(pts, part.mesh.vertices, part.mesh.faces) > 0.5]
        from scipy.spatial import ConvexHull

        hulls = [ConvexHull(p) for p in pieces.vertices]
        depth = np.max([-(inside @ h.equations[:, :3].T + h.equations[:, 3]).max(axis=1) for h in hulls], axis=0)
        assert depth.min() >= -5e-5, g.name
        # the compiler sweeps these very pieces, and the plant builds them (cut into strips: the same solid)
        assert part_pieces(part) is pieces.vertices
        kind, built = collision_pieces(part_body(part))
        if kind == "boxes":
            volume = sum(np.prod(2 * b.half_extents) for b in built)
        else:
            volume = sum(ConvexHull(p).volume for p in built)
        assert volume == pytest.approx(sum(h.volume for h in hulls), rel=1e-9), g.name
        rows[g.name] = (pieces.method, pieces.count)
    assert rows["letter_h"] == ("boxes", 3) and rows["letter_t_inverted"] == ("boxes", 2)
    assert rows["prism6"] == ("hull", 1) and rows["chamfered_block"] == ("hull", 1)
    assert all(rows[n][0] == "coacd" and rows[n][1] > 1 for n in ("chamfered_bracket", "v_block", "hex_nut"))


@pytest.mark.slow  # one CoACD decomposition (~0.5 s) and its re-use
def test_the_cache_beside_the_mesh_is_used_only_when_whole_and_right(tmp_path, monkeypatch):
    from cell.task.files import pieces_cache

    g = next(g for g in mesh_set.ACCEPTED if g.name == "chamfered_bracket")
    path = mesh_set.write_part(tmp_path, g)
    caches = iter(range(100))

    def fresh(path):  # each load without the mesh cache (which would serve the pieces before this cache is read)
        monkeypatch.setenv("CELL_CACHE_DIR", str(tmp_path / f"mesh-cache-{next(caches)}"))
        return load_part(path)

    first = fresh(path).pieces
    assert first.method == "coacd" and not first.cached
    (cached,) = (tmp_path / "parts" / "meshes" / ".cell-cache").glob("chamfered_bracket.*.pieces.json")
    again = fresh(path).pieces
    assert again.cached and all(np.array_equal(a, b) for a, b in zip(again.vertices, first.vertices))
    # corrupt (truncated), edited (a piece moved off the mesh) and wrong-format files are recomputed and replaced
    good = cached.read_text()
    data = json.loads(good)
    data["pieces"][0] = (np.array(data["pieces"][0]) + [0.0, 0.0, 0.01]).tolist()
    for bad in (good[: len(good) // 2], json.dumps(data), "[]"):
        cached.write_text(bad)
        redo = fresh(path).pieces
        assert not redo.cached and all(np.array_equal(a, b) for a, b in zip(redo.vertices, first.vertices))
        assert json.loads(cached.read_text())["digest"] == json.loads(good)["digest"]
    assert pieces_cache.read(tmp_path / "parts" / "meshes", "chamfered_bracket", "0" * 64, fresh(path).mesh) is None


@pytest.mark.slow  # CoACD at each of its thresholds (~2 s)
def test_a_decomposition_beyond_the_bounds_is_refused_in_one_line(tmp_path, monkeypatch):
    from cell.task.files import pieces

    g = next(g for g in mesh_set.ACCEPTED if g.name == "chamfered_bracket")
    path = mesh_set.write_part(tmp_path, g)
    monkeypatch.setattr(pieces, "HAUSDORFF_MAX_M", 1e-9)  # no decomposition is that close
    with pytest.raises(CellInputError) as info:
        load_part(path)
    (line,) = info.value.errors
    assert line.startswith(f"{path}:3:8: mesh.file: mesh ") and "no convex decomposition within the bounds" in line
    assert "simplify the mesh or split the part" in line
    assert not (tmp_path / "parts" / "meshes" / ".cell-cache").exists() or not any(
        (tmp_path / "parts" / "meshes" / ".cell-cache").iterdir())  # nothing cached that is not within the bounds
    from cell.task.files import decompose

    monkeypatch.setattr(decompose, "MAX_DECOMPOSED_FACES", 10)  # before any work: the bracket has 24 triangles
    with pytest.raises(CellInputError) as info:
        load_part(path)
    assert info.value.errors == [f"{path}:3:8: mesh.file: mesh {str(path.parent / 'meshes' / 'chamfered_bracket.stl')!r}: is "
                                 "concave with slanted faces and has 24 triangles: at most 10 for its convex decomposition "
                                 "(CoACD's time grows with them: ~1 min at 5,000); simplify the mesh"]


# --------------------------------------------------------------------------- plant and model agree on the grasp


def _shipped_and_generated(project):
    # the shipped H, T and wedge are the generated letter_h, letter_t_inverted and wedge (the same mesh and pose)
    parts = [load_part(ROOT / "parts" / f"{n}.yaml") for n in ("block", "hex_nut")]
    return parts + [load_part(project / "parts" / f"{g.name}.yaml") for g in mesh_set.ACCEPTED]


@pytest.mark.slow  # ~17 plans and 34 throws on the plant
def test_the_plant_holds_what_the_model_holds_and_rolls_where_it_says(project):
    """Every accepted part: a planned throw is held to release; an over-fast motion rolls it where M_A turns > 0.

    (``tools/grasp_agreement.py`` says how each is measured.)
    """
    layout = load_layout()
    for part in _shipped_and_generated(project):
        thrown = grasp_agreement.held_throw(layout, part)
        assert thrown is not None, f"{part.name}: the model plans none of the goals"
        goal, grasp = thrown
        assert grasp.state == "held", (part.name, goal, grasp.detail)
        onset = grasp_agreement.rolling_onset(layout, part)
        assert onset.M_A_at_rest < 0 and onset.M_B_min > 0, (part.name, onset)  # rests, then can roll only about A
        assert abs(onset.t_plant - onset.t_model) <= 0.003, (part.name, onset)  # "within a few ms"
        assert onset.state in ("rolled_A", "slipped") and onset.t_model - 0.002 <= onset.t_lost <= onset.t_model + 0.03, \
            (part.name, onset)

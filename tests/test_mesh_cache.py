"""The mesh cache (cell.task.files.mesh_cache): an unchanged mesh is read back without trimesh, exactly as parsed;
an entry that is not whole and right is ignored with one warning; a changed or bad mesh is parsed (and refused) again.
"""

from __future__ import annotations

import json
import shutil
import warnings

import numpy as np
import pytest

from cell.task import load_part
from cell.task.files import mesh as mesh_module
from cell.task.files.errors import CellInputError
from cell.task.files.mesh_cache import MeshCacheWarning
from tests import mesh_set
from tests.conftest import ROOT


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A copy of the paper's block (its OBJ, markers and all) in a project of its own, with a cache of its own."""
    (tmp_path / "parts").mkdir()
    shutil.copytree(ROOT / "parts" / "meshes", tmp_path / "parts" / "meshes", ignore=shutil.ignore_patterns(".cell-cache"))
    shutil.copy(ROOT / "parts" / "block.yaml", tmp_path / "parts" / "block.yaml")
    monkeypatch.setenv("CELL_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path


def entries(project):
    return sorted((project / "cache").glob("mesh-*.json"))


def no_parsing(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the mesh was parsed although its cache entry is whole and right")

    monkeypatch.setattr(mesh_module, "parse_mesh_file", refuse)
    monkeypatch.setattr("cell.task.files.load.parse_mesh_file", refuse)


def same_part(a, b):
    assert a.resting == b.resting  # every pose's geometry, bit for bit
    assert np.array_equal(a.mesh_data.vertices, b.mesh_data.vertices) and np.array_equal(a.mesh_data.faces, b.mesh_data.faces)
    assert np.array_equal(a.mesh_data.center_mass, b.mesh_data.center_mass)
    assert np.array_equal(a.mesh_data.mass.inertia, b.mesh_data.mass.inertia)
    assert (a.pieces.method, a.pieces.error) == (b.pieces.method, b.pieces.error)
    assert all(np.array_equal(p, q) for p, q in zip(a.pieces.vertices, b.pieces.vertices, strict=True))


def test_an_unchanged_mesh_is_read_from_the_cache_exactly_as_parsed(project, monkeypatch):
    path = project / "parts" / "block.yaml"
    first = load_part(path)
    (entry,) = entries(project)
    no_parsing(monkeypatch)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshCacheWarning)
        again = load_part(path)
    same_part(again, first)
    # the trimesh built from the cached arrays is the parsed one: the same mass properties and hull
    assert np.array_equal(again.mesh.vertices, first.mesh.vertices) and np.array_equal(again.mesh.faces, first.mesh.faces)
    assert np.allclose(again.mesh.mass_properties.inertia, first.mesh.mass_properties.inertia, rtol=0, atol=1e-18)
    assert np.array_equal(again.mesh.convex_hull.vertices, first.mesh.convex_hull.vertices)
    assert entries(project) == [entry]


@pytest.mark.parametrize("damage", ["truncated", "edited", "other key", "not json"])
def test_a_damaged_entry_is_ignored_with_one_warning_and_replaced(project, damage):
    path = project / "parts" / "block.yaml"
    first = load_part(path)
    (entry,) = entries(project)
    good = entry.read_bytes()
    head, _, payload = good.partition(b"\n")
    if damage == "truncated":
        bad = good[: len(good) // 2]
    elif damage == "edited":  # a vertex moved, the digest left as it was: corrupt
        data = json.loads(payload)
        data["vertices"][0][0] += 0.01
        bad = head + b"\n" + json.dumps(data).encode()
    elif damage == "other key":
        header = json.loads(head)
        header["key"] = "0" * 40
        bad = json.dumps(header).encode() + b"\n" + payload
    else:
        bad = b"\x00\xff garbage"
    entry.write_bytes(bad)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = load_part(path)
    ours = [w for w in caught if issubclass(w.category, MeshCacheWarning)]
    assert len(ours) == 1 and str(entry) in str(ours[0].message), [str(w.message) for w in caught]
    same_part(again, first)
    assert entry.read_bytes() == good  # rewritten whole


def test_a_changed_mesh_is_parsed_again_and_a_bad_one_refused_in_one_line_naming_it(project):
    path = project / "parts" / "block.yaml"
    load_part(path)
    obj = project / "parts" / "meshes" / "block.obj"
    text = obj.read_text()
    lines = text.splitlines()
    del lines[next(i for i, line in enumerate(lines) if line.startswith("f "))]
    obj.write_text("\n".join(lines) + "\n")  # one face dropped: not closed
    with pytest.raises(CellInputError) as e:
        load_part(path)
    (line,) = e.value.errors
    assert "block.yaml" in line and "meshes/block.obj" in line and "not a closed volume" in line
    obj.write_text(text.replace("v ", "v  ", 1))  # the same mesh, other bytes: a new entry, parsed once
    load_part(path)
    assert len(entries(project)) == 2


def test_a_pose_the_cached_mesh_cannot_rest_on_still_lists_the_poses_it_offers(project, monkeypatch):
    path = project / "parts" / "block.yaml"
    load_part(path)
    g = next(g for g in mesh_set.ACCEPTED if g.name == "prism6")
    part = mesh_set.write_part(project, g)
    load_part(part)
    part.write_text(part.read_text().replace(f'down: "{g.down}"', 'down: [0, 0.6, -0.8]'))
    no_parsing(monkeypatch)
    with pytest.raises(CellInputError) as e:
        load_part(part)
    (line,) = e.value.errors
    assert "prism6.yaml" in line and "no face of the mesh has its outward normal" in line and "the mesh rests on" in line

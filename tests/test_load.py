"""The typed YAML loader: the paper's files, analytic truth, and one-line errors for bad files."""

from __future__ import annotations

import json
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

from cell.task import (
    DEFAULT_LAYOUT,
    DEFAULT_PART,
    SCHEMAS,
    CellInputError,
    R_AP,
    arm_model,
    load_layout,
    load_part,
    throw_model,
)
from cell.task.files import load as load_module
from cell.task.files.schema import LayoutFile, PartFile, RestingPose

MM = 1e-3
BLOCK_MASS = 0.029
A_MM, B_MM = 60.0, 30.0  # block edge along the arm, and its height (and depth)

# The arm (and plant) of the paper's cell; its pallets and fixtures are the task layer's (tests/test_task_*.py).
LAYOUT_TEXT = DEFAULT_LAYOUT.read_text().split("\n# ---- the rest of the cell")[0]
PART_TEXT = DEFAULT_PART.read_text()


def close(actual: float, expected: float, rel: float = 1e-9) -> bool:
    return abs(actual - expected) <= rel * abs(expected)


def write(root: Path, rel: str, text: str) -> str:
    """Write ``text`` (dedented) to root/rel; return rel (the path as a user would type it)."""
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text).lstrip("\n"))
    return rel


@pytest.fixture
def cwd(tmp_path, monkeypatch) -> Path:
    """Work in tmp_path, with the block's mesh at parts/meshes/block.obj."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "parts" / "meshes").mkdir(parents=True)
    shutil.copy(DEFAULT_PART.parent / "meshes" / "block.obj", tmp_path / "parts" / "meshes" / "block.obj")
    return tmp_path


def errors_of(loader, path) -> list[str]:
    with pytest.raises(CellInputError) as info:
        loader(path)
    err = info.value
    assert str(err) == "\n".join(err.errors)
    assert all("\n" not in line for line in err.errors)
    return err.errors


# --------------------------------------------------------------------------- the paper's files


def test_paper_files_load():
    part, layout = load_part(DEFAULT_PART), load_layout(DEFAULT_LAYOUT)
    assert part.name == "block" and part.pose_names == ("flat",)
    assert layout.name == "paper_cell" and layout.data.gravity_mps2 == 9.81
    assert load_part().data == part.data and load_layout().data == layout.data  # None = the defaults
    assert part.mesh.is_volume
    assert np.allclose(part.mesh.extents, [A_MM * MM, B_MM * MM, B_MM * MM], rtol=1e-12)


def expected_flat() -> dict[str, float]:
    m, a, b = BLOCK_MASS, A_MM * MM, B_MM * MM
    return {"mass": m, "inertia": m * (a**2 + b**2) / 12, "height": b / 2, "l_A": a / 2, "l_B": a / 2}


def assert_geometry(geom, expected: dict[str, float]) -> None:
    for name, value in expected.items():
        assert close(getattr(geom, name), value), (name, getattr(geom, name), value)


def test_block_geometry_matches_analytic_box():
    assert_geometry(load_part(DEFAULT_PART).geometry("flat"), expected_flat())


def test_shape_variant_gives_the_same_numbers(cwd):
    rel = write(cwd, "parts/box.yaml", PART_TEXT.replace(
        "mesh: {file: meshes/block.obj, units: mm}", "shape: {box_mm: [60, 30, 30]}"))
    part = load_part(rel)
    assert part.data.mesh is None and part.data.shape.box_mm == (60, 30, 30)
    assert_geometry(part.geometry(), expected_flat())


@pytest.mark.parametrize("source", ["mesh", "shape"])
def test_standing_on_end(cwd, source):
    body = "mesh: {file: meshes/block.obj, units: mm}" if source == "mesh" else "shape: {box_mm: [60, 30, 30]}"
    rel = write(cwd, "parts/end.yaml", f"""
        name: end
        density_kgpm3: {BLOCK_MASS / (A_MM * B_MM * B_MM * MM**3)!r}
        {body}
        resting_poses:
          - {{name: flat, down: -z, outward: +x}}
          - {{name: on_end, down: -x, outward: +z}}
        """)
    part = load_part(rel)
    m, a, b = BLOCK_MASS, A_MM * MM, B_MM * MM
    assert close(part.mass, m)
    assert_geometry(part.geometry("on_end"), {"mass": m, "inertia": m * (a**2 + b**2) / 12,
                                              "height": a / 2, "l_A": b / 2, "l_B": b / 2})


def test_R_AP_maps_outward_to_u_and_up_to_v():
    axes = {"+x": 0, "+y": 1, "+z": 2}
    for down in ("+x", "-x", "+y", "-y", "+z", "-z"):
        for outward in ("+x", "-x", "+y", "-y", "+z", "-z"):
            if down[1] == outward[1]:
                continue
            R = R_AP(RestingPose(name="p", down=down, outward=outward))
            assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
            e_out = np.eye(3)[axes["+" + outward[1]]] * (1 if outward[0] == "+" else -1)
            e_down = np.eye(3)[axes["+" + down[1]]] * (1 if down[0] == "+" else -1)
            assert np.allclose(R @ e_out, [1, 0, 0]) and np.allclose(R @ e_down, [0, -1, 0])


def test_arm_model_by_hand():
    arm = arm_model(load_layout(DEFAULT_LAYOUT))
    L, W, t = 0.620, 0.150, 0.006
    m = 2700 * L * W * t
    assert close(arm.inertia, m * (L**2 + t**2) / 12 + m * (t / 2) ** 2)
    assert arm.first_moment_u == 0.0 and close(arm.first_moment_v, -m * t / 2)
    assert close(arm.theta_min, -np.pi / 2) and close(arm.theta_max, np.pi / 2)
    assert close(arm.theta_dot_max, 4 * np.pi)
    assert arm.torque_curve.speeds == (0.0, arm.theta_dot_max)
    assert close(arm.torque_curve.torques[0], 18.0) and close(arm.torque_curve.torques[1], 12.6)
    assert arm.viscous_friction == 0.05
    assert (arm.radius_min, arm.radius_max) == (0.1, 0.3)
    assert close(arm.plate_thickness, 0.004) and close(arm.stopper_height, 0.002)


def test_arm_model_with_pivot_offset_and_extra_inertia(cwd):
    # Pivot 50 mm inward (the outer end 360 mm away); 1e-3 is a number, not YAML 1.1's string.
    text = LAYOUT_TEXT.replace("pivot_offset_mm: 0 ", "pivot_offset_mm: -50").replace(
        "extra_inertia_kgm2: 0.0", "extra_inertia_kgm2: 1e-3")
    arm = arm_model(load_layout(write(cwd, "layouts/offset.yaml", text)))
    L, W, t, off = 0.620, 0.150, 0.006, -0.050
    m = 2700 * L * W * t
    assert close(arm.inertia, m * (L**2 + t**2) / 12 + m * (off**2 + (t / 2) ** 2) + 1e-3)
    assert close(arm.first_moment_u, -m * off) and close(arm.first_moment_v, -m * t / 2)


def test_throw_model_and_poses():
    layout, part = load_layout(DEFAULT_LAYOUT), load_part(DEFAULT_PART)
    model = throw_model(layout, part)
    assert model.part == part.geometry("flat") and model.gravity == 9.81
    assert close(model.d, 0.019)  # 4 mm thin plate + 15 mm: DESIGN.md's d ≈ 0.019 m
    with pytest.raises(CellInputError) as info:
        throw_model(layout, part, "flta")
    assert "has no resting pose 'flta' (did you mean 'flat'? poses: flat)" in str(info.value)


def test_json_schema_exports_with_descriptions():
    for model in SCHEMAS.values():
        schema = json.loads(json.dumps(model.model_json_schema()))
        for definition in [schema, *schema.get("$defs", {}).values()]:
            assert definition["additionalProperties"] is False
            for name, prop in definition["properties"].items():
                assert prop.get("description"), name


# --------------------------------------------------------------------------- bad files: one line each


def test_negative_value_points_at_key(cwd):
    rel = write(cwd, "layouts/paper_cell.yaml", LAYOUT_TEXT.replace("peak_Nm: 18", "peak_Nm: -3"))
    assert errors_of(load_layout, rel) == ["layouts/paper_cell.yaml:12:5: arm.torque.peak_Nm: must be > 0 (got -3)"]


def test_unknown_key_did_you_mean(cwd):
    rel = write(cwd, "layouts/l.yaml", LAYOUT_TEXT.replace("stoppers: {height_mm: 2}", "stoppers: {hieght_mm: 2}"))
    assert errors_of(load_layout, rel) == [
        "layouts/l.yaml:16:14: arm.stoppers.hieght_mm: unknown key (did you mean 'height_mm'? allowed: height_mm)",
        "layouts/l.yaml:16:3: arm.stoppers.height_mm: required key missing",
    ][::-1]


def test_wrong_type(cwd):
    rel = write(cwd, "parts/p.yaml", PART_TEXT.replace("mass_kg: 0.029", 'mass_kg: "0.029"'))
    assert errors_of(load_part, rel) == ["parts/p.yaml:3:1: mass_kg: must be a number (got '0.029')"]


def test_wrong_axis_in_a_list_item(cwd):
    rel = write(cwd, "parts/p.yaml", PART_TEXT.replace("down: -z", "down: z"))
    assert errors_of(load_part, rel) == [
        "parts/p.yaml:8:5: resting_poses[0].down: must be one of '+x', '-x', '+y', '-y', '+z' or '-z' (got 'z')"]


def test_missing_mesh_file(cwd):
    rel = write(cwd, "parts/p.yaml", PART_TEXT.replace("meshes/block.obj", "meshes/blok.obj"))
    assert errors_of(load_part, rel) == [
        "parts/p.yaml:4:8: mesh.file: mesh file not found (looked for 'parts/meshes/blok.obj')"]


def test_mesh_path_escaping(cwd):
    write(cwd, "elsewhere/block.obj", (cwd / "parts/meshes/block.obj").read_text())
    rel = write(cwd, "parts/p.yaml", PART_TEXT.replace("meshes/block.obj", "../elsewhere/block.obj"))
    assert errors_of(load_part, rel) == [
        "parts/p.yaml:4:8: mesh.file: must lie in the part file's folder or below it (got '../elsewhere/block.obj')"]
    rel = write(cwd, "parts/q.yaml", PART_TEXT.replace("meshes/block.obj", str(cwd / "parts/meshes/block.obj")))
    assert errors_of(load_part, rel)[0].startswith("parts/q.yaml:4:8: mesh.file: must be relative to the part file's folder")
    # `..` that stays inside is fine
    load_part(write(cwd, "parts/r.yaml", PART_TEXT.replace("meshes/block.obj", "meshes/../meshes/block.obj")))


def test_mesh_not_closed_or_not_loadable(cwd):
    lines = (cwd / "parts/meshes/block.obj").read_text().splitlines()
    last_face = max(i for i, line in enumerate(lines) if line.startswith("f "))
    write(cwd, "parts/meshes/open.obj", "\n".join(lines[:last_face] + lines[last_face + 1:]) + "\n")  # one triangle short
    write(cwd, "parts/meshes/junk.obj", "this is not a mesh\n")
    rel = write(cwd, "parts/p.yaml", PART_TEXT.replace("meshes/block.obj", "meshes/open.obj"))
    assert errors_of(load_part, rel) == ["parts/p.yaml:4:8: mesh.file: mesh 'parts/meshes/open.obj' is not a closed "
                                         "volume (expected watertight, consistently wound, positive volume)"]
    rel = write(cwd, "parts/q.yaml", PART_TEXT.replace("meshes/block.obj", "meshes/junk.obj"))
    assert errors_of(load_part, rel) == ["parts/q.yaml:4:8: mesh.file: mesh 'parts/meshes/junk.obj' has no triangles"]


def test_pose_that_tips_over(cwd):
    # A parallelepiped leaning so far that its CoM is beyond its bottom face (mm).
    v = [(0, 0, 0), (10, 0, 0), (10, 10, 0), (0, 10, 0), (30, 0, 10), (40, 0, 10), (40, 10, 10), (30, 10, 10)]
    f = [(1, 3, 2), (1, 4, 3), (5, 6, 7), (5, 7, 8), (1, 2, 6), (1, 6, 5),
         (2, 3, 7), (2, 7, 6), (3, 4, 8), (3, 8, 7), (4, 1, 5), (4, 5, 8)]
    write(cwd, "parts/meshes/lean.obj", "".join(f"v {x} {y} {z}\n" for x, y, z in v)
          + "".join(f"f {a} {b} {c}\n" for a, b, c in f))
    rel = write(cwd, "parts/lean.yaml", """
        name: lean
        mass_kg: 0.01
        mesh: {file: meshes/lean.obj, units: mm}
        resting_poses:
          - {name: side, down: -y, outward: +x}
          - {name: flat, down: -z, outward: +x}
        """)
    errors = errors_of(load_part, rel)
    assert len(errors) == 1 and errors[0].startswith("parts/lean.yaml:6:5: resting_poses[1]: ")
    assert "tip over" in errors[0]


def test_yaml_syntax_error(cwd):
    rel = write(cwd, "layouts/l.yaml", "name: x\narm:\n  plate: {length_mm: 620\n  pivot_offset_mm: 0\n")
    [line] = errors_of(load_layout, rel)
    assert line.startswith("layouts/l.yaml:4:") and "YAML syntax error: " in line and "at 3:10" in line
    rel = write(cwd, "layouts/m.yaml", "name: x\n  gravity_mps2: 9.81\n")
    assert errors_of(load_layout, rel) == ["layouts/m.yaml:2:15: YAML syntax error: mapping values are not allowed here"]


def test_duplicate_key(cwd):
    rel = write(cwd, "parts/p.yaml", PART_TEXT.replace("name: block\n", "name: block\nname: brick\n"))
    assert errors_of(load_part, rel) == [
        "parts/p.yaml:3:1: name: duplicate key 'name' (first given at line 2, col 1)"]


def test_empty_file_and_not_a_mapping(cwd):
    for text in ("", "# nothing but a comment\n", "\n\n"):
        rel = write(cwd, "parts/empty.yaml", text)
        assert errors_of(load_part, rel) == ["parts/empty.yaml:1:1: the file is empty (expected a mapping with keys: "
                                             f"{', '.join(PartFile.model_fields)})"]
    rel = write(cwd, "layouts/list.yaml", "- name: x\n")
    assert errors_of(load_layout, rel) == ["layouts/list.yaml:1:1: the top level must be a mapping of keys "
                                           f"(got a list; expected keys: {', '.join(LayoutFile.model_fields)})"]


def test_missing_file_and_default_not_found(cwd, monkeypatch):
    assert errors_of(load_layout, "layouts/nope.yaml") == ["layouts/nope.yaml: file not found"]
    assert errors_of(load_layout, "parts") == ["parts: is a folder, not a file"]
    monkeypatch.setattr(load_module, "DEFAULT_PART", cwd / "gone" / "block.yaml")
    [line] = errors_of(load_part, None)
    assert "default part file not found" in line and str(cwd / "gone") in line


def test_several_errors_at_once(cwd):
    rel = write(cwd, "layouts/bad.yaml", """
        name: bad
        arm:
          plate: {length_mm: 620, width_mm: 150, thickness_mm: 0, density_kgpm3: 2700}
          theta_min_deg: -90
          theta_max_deg: 120
          theta_dot_max_deg_s: 720
          torque: {peak_Nm: 18, speed_curve: [[0.0, 1.0], [1.0, 0.7]]}
          viscous_friction_Nms: yes
          thrower_plate: {thickness_mm: 4, radius_min_mm: 100, radus_max_mm: 300}
          stoppers: {height_mm: 2}
          colour: red
        """)
    assert errors_of(load_layout, rel) == [
        "layouts/bad.yaml:3:42: arm.plate.thickness_mm: must be > 0 (got 0)",
        "layouts/bad.yaml:5:3: arm.theta_max_deg: must be <= 90 (got 120)",
        "layouts/bad.yaml:8:3: arm.viscous_friction_Nms: must be a number (got 'yes')",
        "layouts/bad.yaml:9:3: arm.thrower_plate.radius_max_mm: required key missing",
        "layouts/bad.yaml:9:56: arm.thrower_plate.radus_max_mm: unknown key (did you mean 'radius_max_mm'? "
        "allowed: thickness_mm, radius_min_mm, radius_max_mm, friction)",
        "layouts/bad.yaml:11:3: arm.colour: unknown key (allowed: plate, pivot_offset_mm, extra_inertia_kgm2, "
        "theta_min_deg, theta_max_deg, theta_dot_max_deg_s, torque, viscous_friction_Nms, thrower_plate, stoppers)",
    ]


@pytest.mark.parametrize("old, new, expected", [
    ("[[0.0, 1.0], [1.0, 0.7]]", "[[0.1, 1.0], [1.0, 0.7]]", "13:20: arm.torque.speed_curve[0][0]: the curve must start at speed 0 (got 0.1)"),
    ("[[0.0, 1.0], [1.0, 0.7]]", "[[0.0, 1.0], [0.9, 0.7]]", "13:32: arm.torque.speed_curve[1][0]: the curve must end at speed 1 = theta_dot_max (got 0.9)"),
    ("[[0.0, 1.0], [1.0, 0.7]]", "[[0.0, 1.0], [0.5, 0.7], [1.0, 0.65]]",
     "13:31: arm.torque.speed_curve[1]: the curve must be concave (each segment no flatter than the one before): "
     "this point lies below the line through its neighbours"),
    ("[[0.0, 1.0], [1.0, 0.7]]", "[[0.0, 1.0], [1.0, 1.2]]", "13:37: arm.torque.speed_curve[1][1]: torque fractions must not increase with speed (got 1.2 after 1)"),
    ("theta_min_deg: -90", "theta_min_deg: 90", "9:3: arm.theta_max_deg: must be > theta_min_deg (90) (got 90)"),
    ("radius_min_mm: 100", "radius_min_mm: 400", "15:56: arm.thrower_plate.radius_max_mm: must be >= radius_min_mm (400) (got 300)"),
    ("radius_max_mm: 300", "radius_max_mm: 350", "15:56: arm.thrower_plate.radius_max_mm: must be <= 310, the plate's outer end from the pivot (got 350)"),
    ("gravity_mps2: 9.81", "gravity_mps2: .inf", "3:1: gravity_mps2: must be a finite number (got inf)"),
])
def test_layout_rules(cwd, old, new, expected):
    assert old in LAYOUT_TEXT
    rel = write(cwd, "layouts/l.yaml", LAYOUT_TEXT.replace(old, new))
    assert errors_of(load_layout, rel) == [f"layouts/l.yaml:{expected}"]


@pytest.mark.parametrize("old, new, expected", [
    ("mass_kg: 0.029", "mass_kg: 0.029\ndensity_kgpm3: 700", "4:1: density_kgpm3: give only one of mass_kg / density_kgpm3 (also got mass_kg)"),
    ("outward: +x", "outward: -z", "9:5: resting_poses[0].outward: must be perpendicular to down (-z): one of +x, -x, +y, -y"),
    ("name: block", "name: my block", "2:1: name: must be a name of letters, digits, '_', '-' and '.' (got 'my block')"),
    ("units: mm", "units: inch", "4:32: mesh.units: must be one of 'm' or 'mm' (got 'inch')"),
    ("mass_kg: 0.029", "mass_kg: !!python/object:os.system 0", "3:10: mass_kg: unsupported tag !!python/object:os.system (plain values only)"),
])
def test_part_rules(cwd, old, new, expected):
    assert old in PART_TEXT
    rel = write(cwd, "parts/p.yaml", PART_TEXT.replace(old, new))
    assert errors_of(load_part, rel) == [f"parts/p.yaml:{expected}"]


def test_yaml_scalars_are_not_surprising(cwd):
    rel = write(cwd, "parts/no.yaml", PART_TEXT.replace("name: block", "name: no").replace("mass_kg: 0.029", "mass_kg: 2.9e-2"))
    part = load_part(rel)
    assert part.name == "no" and part.data.mass_kg == 0.029


def test_no_resting_pose(cwd):
    text = PART_TEXT[: PART_TEXT.index("resting_poses:")] + "resting_poses: []\n"
    assert errors_of(load_part, write(cwd, "parts/p.yaml", text)) == [
        "parts/p.yaml:6:1: resting_poses: must have at least 1 item (got 0)"]


def test_specs_are_frozen():
    part = load_part(DEFAULT_PART)
    with pytest.raises(Exception):
        part.data.resting_poses[0].name = "other"  # type: ignore[misc]
    with pytest.raises(TypeError):
        part.resting["other"] = part.geometry()  # type: ignore[index]
    assert isinstance(part.data.resting_poses, tuple)

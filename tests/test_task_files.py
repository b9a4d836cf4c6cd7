"""The task layer's files as a user meets them: every shipped file validates, broken ones give one line each."""

from __future__ import annotations

import json
import random
import re
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from conftest import ROOT, run_cli as run
from cell.task.files.marked_yaml import parse
from cell.task.files.schema import json_schema
from cell.task.validate import file_kind

SHIPPED = sorted(str(p.relative_to(ROOT)) for folder in ("parts", "layouts", "tasks") for p in (ROOT / folder).glob("*.yaml"))
BROKEN = ROOT / "tests" / "broken"


@pytest.fixture
def at_root(monkeypatch):
    monkeypatch.chdir(ROOT)


def test_shipped_files_are_all_there():
    assert {"parts/block.yaml", "parts/h_part.yaml", "parts/t_part.yaml", "layouts/paper_cell.yaml",
            "tasks/paper_throw.yaml", "tasks/sort_three.yaml", "tasks/assemble_ht.yaml"} <= set(SHIPPED)


def test_every_shipped_file_validates(capsys, at_root):
    code, out, err = run(capsys, "validate", *SHIPPED)
    assert code == 0, out + err
    assert out.splitlines() == [f"{f}: ok ({file_kind(f)})" for f in SHIPPED]
    assert {file_kind(f) for f in SHIPPED} == {"part", "layout", "job"}


def test_exported_schema_validates_the_shipped_files(capsys):
    code, out, _ = run(capsys, "schema")
    assert code == 0
    schema = json.loads(out)
    assert schema == json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    anything = jsonschema.Draft202012Validator(schema)
    for f in SHIPPED:
        data = parse((ROOT / f).read_text()).data  # the same parser the loader uses (no YAML 1.1 surprises)
        assert not list(anything.iter_errors(data)), f
        own = jsonschema.Draft202012Validator(json_schema(file_kind(f)))
        assert not list(own.iter_errors(data)), f
        others = [k for k in ("part", "layout", "job") if k != file_kind(f)]
        assert all(list(jsonschema.Draft202012Validator(json_schema(k)).iter_errors(data)) for k in others), f


def test_schema_rejects_what_the_loader_rejects():
    job = parse((ROOT / "tasks/sort_three.yaml").read_text()).data
    v = jsonschema.Draft202012Validator(json_schema("job"))
    assert not list(v.iter_errors(job))
    for bad in ({**job, "sortt": job["sort"]}, {**job, "margin_mm": "3"}, {**job, "margin_mm": -1},
                {**job, "sort": [{**job["sort"][0], "ydot": "upwards"}]}):
        assert list(v.iter_errors(bad))


# file: the exact lines `cell validate` prints for it (every problem of the file, in file order)
EXPECTED = {
    "unknown_key.yaml": [
        "tests/broken/unknown_key.yaml:14:5: pallets[0].nests.pocket: required key missing",
        "tests/broken/unknown_key.yaml:16:7: pallets[0].nests.pokcet: unknown key (did you mean 'pocket'? allowed: "
        "count, pitch_mm, pocket, holds, catch_mm, ledge)",
    ],
    "wrong_type.yaml": [
        "tests/broken/wrong_type.yaml:5:1: margin_mm: must be a number (got '3')",
        "tests/broken/wrong_type.yaml:10:5: sort[0]: must be a mapping of keys (got a list)",
    ],
    "negative_size.yaml": ["tests/broken/negative_size.yaml:16:7: pallets[0].nests.pitch_mm: must be > 0 (got -40)"],
    "missing_mesh.yaml": [
        "tests/broken/missing_mesh.yaml:4:8: mesh.file: mesh file not found (looked for 'tests/broken/meshes/lost.obj')"],
    "escapes_project.yaml": [
        f"tests/broken/escapes_project.yaml:3:1: layout: must stay inside the project folder {str(ROOT)!r} "
        f"(got '../../../etc/cell_layout.yaml', which resolves to {str(ROOT.parent / 'etc/cell_layout.yaml')!r})"],
    # the numbers in these two: test_the_numbers_of_the_geometric_errors_are_true
    "pallet_on_arm.yaml": [
        r"tests/broken/pallet_on_arm.yaml:13:5: pallets\[0\].pose: tray lies in the arm's swept region \(the arm reaches "
        r"it at θ = (-?\d+)°; keep it clear of the plate, which reaches (\d+) mm from the pivot\)"],
    "unreachable_nest.yaml": [
        r"tests/broken/unreachable_nest.yaml:13:5: pallets\[0\].pose: nest 0 of 'far' \(mouth at x = -1.500 m, y = 2.500 m\) "
        r"is out of reach: the easiest flight through it needs ([0-9.]+) × the arm's top speed"],
    "unknown_names.yaml": [
        "tests/broken/unknown_names.yaml:7:21: feed.sequence[0].pose: part 'block' has no resting pose 'flta' "
        "(did you mean 'flat'? poses: flat)",
        "tests/broken/unknown_names.yaml:9:19: sort[0].pallet: unknown pallet 'palet_B' (did you mean 'pallet_B'? "
        "pallets: pallet_A, pallet_B, pallet_C)",
    ],
    "turned_over.yaml": [
        "tests/broken/turned_over.yaml:9:5: assemble[0].at: h_part arriving 'upright' would have to turn over to sit "
        "like this (a planar throw keeps the face it shows the viewer)"],
    "assembly_order.yaml": [
        "tests/broken/assembly_order.yaml:7:8: feed.sequence[0].part: step 'first' needs h_part, the feed brings t_part",
        "tests/broken/assembly_order.yaml:12:5: assemble[0].onto: must be a fixture or an earlier step "
        "('second' is this step or a later one)",
        "tests/broken/assembly_order.yaml:16:5: assemble[1].onto: must be a fixture or an earlier step "
        "(did you mean 'inverted_t'? targets: inverted_t, first)",
    ],
    "not_yaml.yaml": [
        "tests/broken/not_yaml.yaml:4:7: YAML syntax error: expected ',' or ']', but got ':' (while parsing a flow "
        "sequence at 3:8)"],
}


def test_the_broken_suite_is_complete():
    assert sorted(EXPECTED) == sorted(p.name for p in BROKEN.glob("*.yaml"))


GEOMETRIC = ("pallet_on_arm.yaml", "unreachable_nest.yaml")  # their lines are patterns: the numbers are checked below


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_broken_file_gives_its_one_line_errors(capsys, at_root, name):
    code, out, err = run(capsys, "validate", f"tests/broken/{name}")
    assert code == 2
    if name in GEOMETRIC:
        assert len(out.splitlines()) == 1 and re.fullmatch(EXPECTED[name][0], out.strip()), out
    else:
        assert out.splitlines() == EXPECTED[name]
    assert "Traceback" not in out + err and "internal error" not in out + err


def _overlap(P, Q) -> bool:
    """Two convex polygons (k, 2) overlap: no edge normal of either separates them (separating axes)."""
    for poly in (P, Q):
        edges = np.roll(poly, -1, axis=0) - poly
        for n in np.column_stack([edges[:, 1], -edges[:, 0]]):
            a, b = P @ n, Q @ n
            if a.max() <= b.min() + 1e-12 or b.max() <= a.min() + 1e-12:
                return False
    return True


def test_the_numbers_of_the_geometric_errors_are_true(capsys, at_root):
    """The angle at which the arm first meets the tray, and how much faster than the arm can a flight through the
    far nest must be, checked without the layout checks' own code: by rotating the plate into the tray's
    rectangles, and with the free-direction minimum speed of a ballistic shot and the model's flight inverse."""
    from cell.task import load_part, read_layout, throw_model
    from cell.task.geometry.scene import pallet_body

    _, out, _ = run(capsys, "validate", "tests/broken/pallet_on_arm.yaml")
    angle, reach = (int(v) for v in re.fullmatch(EXPECTED["pallet_on_arm.yaml"][0], out.strip()).groups())
    layout = read_layout("tests/broken/pallet_on_arm.yaml")  # the file alone: its geometry is what is wrong
    a = layout.data.arm
    assert reach == a.plate.length_mm / 2 + abs(a.pivot_offset_mm)
    top = (a.thrower_plate.thickness_mm + a.stoppers.height_mm) * 1e-3
    plate = np.array([[-0.31, -0.006], [0.31, -0.006], [0.31, top], [-0.31, top]])
    tray = pallet_body(layout.data.pallets[0])
    pieces = [tray.X_WP.apply(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])) for x0, x1, y0, y1 in tray.rects]

    def touches(theta_deg):
        c, s_ = np.cos(np.radians(theta_deg)), np.sin(np.radians(theta_deg))
        arm = plate @ np.array([[c, s_], [-s_, c]])
        return any(_overlap(arm, p) for p in pieces)

    first = next(t for t in np.arange(a.theta_min_deg, a.theta_max_deg, 0.05) if touches(t))  # turning up from θ_min
    assert abs(first - angle) <= 0.5

    _, out, _ = run(capsys, "validate", "tests/broken/unreachable_nest.yaml")
    ratio = float(re.fullmatch(EXPECTED["unreachable_nest.yaml"][0], out.strip()).group(1))
    layout = read_layout("tests/broken/unreachable_nest.yaml")
    model = throw_model(layout, load_part())
    q = pallet_body(layout.data.pallets[0]).nests[0].X_WN.p
    g, w_max = 9.81, model.arm.theta_dot_max
    theta = np.radians(np.linspace(-90, 90, 361))[:, None]
    rho = np.linspace(model.arm.radius_min, np.hypot(model.arm.radius_max, 0.07), 50)[None, :]
    px, py = -rho * np.sin(theta), rho * np.cos(theta)  # every release point the arm's CoM positions can have
    dx, dy = q[0] - px, q[1] - py
    free = np.sqrt(g * (dy + np.hypot(dx, dy))) / (w_max * rho)  # the least speed of any shot, in any direction
    assert ratio >= free.min() - 0.01 and ratio > 1.02
    for phi in np.radians([0, 90, 180, 270]):
        for ydot in (-4.0, 0.0, 4.0):
            assert not any(r.feasible for r in model.releases([q[0], q[1], phi, ydot]))


def test_several_files_at_once(capsys, at_root):
    code, out, err = run(capsys, "validate", "parts/block.yaml", "tests/broken/negative_size.yaml", "no/such.yaml")
    assert code == 2
    assert out.splitlines() == ["parts/block.yaml: ok (part)", *EXPECTED["negative_size.yaml"], "no/such.yaml: file not found"]
    assert "2 of 3 file(s) have problems" in err


def _mutations(text: str, rng: random.Random, n: int):
    """Damaged copies of a file: a line dropped, doubled or cut, a value swapped for an odd token."""
    tokens = ["", "-1", "0", "1e9", "null", "[]", "{}", "x", "'", "[1, 2", "!!python/object:os.system x", "&a", "*b",
              "{down: +q}", ".nan", "- - -", ":"]
    lines = text.splitlines()
    for _ in range(n):
        new = list(lines)
        i = rng.randrange(len(new))
        kind = rng.randrange(4)
        if kind == 0:
            del new[i]
        elif kind == 1:
            new.insert(i, new[i])
        elif kind == 2:
            new[i] = new[i][: rng.randrange(len(new[i]) + 1)]
        elif ":" in new[i]:
            key = new[i].split(":")[0]
            new[i] = f"{key}: {rng.choice(tokens)}"
        yield "\n".join(new) + "\n"


@pytest.mark.slow
def test_no_damaged_file_makes_a_traceback(capsys, tmp_path, monkeypatch):
    rng = random.Random(5)
    for folder in ("parts", "layouts", "tasks"):
        (tmp_path / folder).mkdir()
    (tmp_path / "parts" / "meshes").mkdir()
    for mesh in ("block", "h_part", "t_part"):
        (tmp_path / "parts" / "meshes" / f"{mesh}.obj").write_text((ROOT / f"parts/meshes/{mesh}.obj").read_text())
    for f in ("parts/block.yaml", "parts/h_part.yaml", "parts/t_part.yaml", "layouts/paper_cell.yaml"):
        (tmp_path / f).write_text((ROOT / f).read_text())
    monkeypatch.chdir(tmp_path)
    cases = [("parts/t_part.yaml", 12), ("layouts/paper_cell.yaml", 12), ("tasks/sort_three.yaml", 12),
             ("tasks/assemble_ht.yaml", 12)]
    seen = set()
    for f, n in cases:
        original = (ROOT / f).read_text()
        for k, text in enumerate(_mutations(original, rng, n)):
            target = tmp_path / f if f.startswith("tasks") else tmp_path / f"{Path(f).parent}/m{k}_{Path(f).name}"
            target.write_text(text)
            code, out, err = run(capsys, "validate", str(target.relative_to(tmp_path)))
            assert code in (0, 2), (f, text, out, err)
            assert "Traceback" not in out + err and "internal error" not in out + err, (f, text, out, err)
            if code == 2:
                assert all(line.startswith(("parts/", "layouts/", "tasks/")) for line in out.splitlines()), out
            seen.add(code)
    assert seen == {0, 2}


def test_a_random_feed_is_drawn_from_its_seed():
    from cell.task import load_part
    from cell.task.compile.job import expand_feed
    from cell.task.files.schema_job import JobFile

    block = load_part(ROOT / "parts/block.yaml")
    data = {"name": "j", "layout": "l.yaml", "parts": ["p.yaml"], "sort": [{"part": "block", "pallet": "pallet_A"}],
            "feed": {"random": {"seed": 4, "count": 200, "mix": [{"part": "block", "weight": 3}, {"part": "block", "pose": "flat"}]}}}
    feed = expand_feed(JobFile.model_validate(data), {"block": block})
    assert feed == expand_feed(JobFile.model_validate(data), {"block": block})  # the same seed, the same parts
    assert len(feed) == 200 and {a.pose for a in feed} == {"flat"}
    first = sum(a.where == ("feed", "random", "mix", 0) for a in feed)
    assert 130 < first < 170  # weight 3 : 1
    other = expand_feed(JobFile.model_validate({**data, "feed": {"random": {**data["feed"]["random"], "seed": 5}}}),
                        {"block": block})
    assert [a.where for a in other] != [a.where for a in feed]


def test_kind_is_told_by_folder_keys_or_flag(capsys, at_root):
    code, out, _ = run(capsys, "validate", "--kind", "part", "tests/broken/negative_size.yaml")
    assert code == 2 and "arm: unknown key" in out  # read as a part, the layout's keys are unknown
    assert file_kind("tests/broken/negative_size.yaml") == "layout" and file_kind("tests/broken/wrong_type.yaml") == "job"
    assert file_kind("tests/broken/missing_mesh.yaml") == "part"

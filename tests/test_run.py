"""`cell run`: whole jobs end to end on the plant, their logs read back, interruption, seeds, capture models."""

from __future__ import annotations

import json
import shutil
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from cell.log.read import iter_log, read_attachments, read_metadata, read_summary
from cell.run import RunOptions, run_job
from conftest import ROOT, cell_process, run_cli

pytestmark = pytest.mark.slow  # every test here runs a whole job

PAPER = str(ROOT / "tasks" / "paper_throw.yaml")


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """`cell run tasks/paper_throw.yaml --json` once: (exit code, JSON, log path)."""
    out = tmp_path_factory.mktemp("run") / "paper.mcap"
    from cell.cli import main
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["run", PAPER, "-o", str(out), "--json"])
    return code, json.loads(buf.getvalue()), out


def test_short_job_end_to_end(paper_run):
    code, result, out = paper_run
    assert code == 0
    assert set(result) >= {"job", "log", "parts", "success", "wall_time_s"}
    assert result["job"] == "paper_throw" and result["success"] is True and result["log"] == str(out)
    (part,) = result["parts"]
    assert set(part) == {"part", "target", "success", "trials", "final_error", "collision", "reason"}
    assert part["part"] == "block" and part["target"] == "pallet_A[0]" and part["success"]
    assert part["collision"] is None and part["reason"] is None and 1 <= part["trials"] <= 10
    assert part["final_error"]["position_mm"] < 5.0 and part["final_error"]["phi_deg"] < 2.0
    assert result["capture"] == "physics"


def test_log_decodes_with_foxglove_schemas_and_one_clock(paper_run):
    _, result, out = paper_run
    summary = read_summary(out)
    assert summary is not None and summary.statistics.message_count > 1000
    schemas = {s.name: s for s in summary.schemas.values()}
    channels = {c.topic: c for c in summary.channels.values()}
    scene = {t: "foxglove.SceneUpdate" for t in ("/scene/cell", "/scene/arm", "/scene/parts", "/scene/flights")}
    for topic, schema in {**scene, "/tf": "foxglove.FrameTransforms", "/events": "foxglove.Log",
                          "/camera/image": "foxglove.CompressedImage"}.items():
        assert schemas[summary.schemas[channels[topic].schema_id].name].encoding == "protobuf"
        assert summary.schemas[channels[topic].schema_id].name == schema
    for topic in ("/arm/state", "/arm/grasp", "/plan", "/camera/markers", "/camera/fit", "/learning", "/job/goals",
                  "/outcome", "/summary"):
        schema = summary.schemas[channels[topic].schema_id]
        assert channels[topic].message_encoding == "json" and schema.encoding == "jsonschema"
        assert json.loads(schema.data)["type"] == "object"

    last = defaultdict(int)
    count = 0
    parents: dict[str, set] = defaultdict(set)
    frame_ids = set()
    for m in iter_log(out):  # every message decodes
        count += 1
        assert m.log_time >= last[m.topic], f"{m.topic} went back in time"
        last[m.topic] = m.log_time
        if m.topic == "/tf":
            for tr in m.message.transforms:
                parents[tr.child_frame_id].add(tr.parent_frame_id)
                q = tr.rotation
                assert abs(q.x**2 + q.y**2 + q.z**2 + q.w**2 - 1.0) < 1e-6  # set, unit
        elif m.topic.startswith("/scene/"):
            for e in m.message.entities:
                frame_ids.add(e.frame_id)
                for c in e.cubes:
                    assert c.size.x > 0 and c.size.y > 0 and c.size.z > 0 and c.color.a > 0
                    o = c.pose.orientation
                    assert abs(o.x**2 + o.y**2 + o.z**2 + o.w**2 - 1.0) < 1e-6
                for t in e.triangles:
                    assert len(t.indices) % 3 == 0 and len(t.points) > 0 and t.color.a > 0
        elif m.topic == "/camera/image":
            assert m.message.format == "jpeg" and m.message.data[:2] == b"\xff\xd8"
        elif m.topic == "/arm/state":
            assert np.isfinite(m.message["theta"]) and m.message["tau_limit"] > 0
    assert count == summary.statistics.message_count
    # frames form a tree rooted at the world: one parent each, no cycles, every entity's frame in it
    assert all(len(p) == 1 for p in parents.values())
    parent = {c: next(iter(p)) for c, p in parents.items()}
    for child in parent:
        seen, f = set(), child
        while f in parent:
            assert f not in seen
            seen.add(f)
            f = parent[f]
        assert f == "world"
    assert frame_ids <= set(parent) | {"world"}
    # simulated time in ns: a few seconds of plant time, not wall-clock epoch
    assert 1e9 < max(last.values()) < 60e9
    attachments = read_attachments(out)
    assert "tasks/paper_throw.yaml" in attachments and "layouts/paper_cell.yaml" in attachments
    meta = read_metadata(out)
    assert meta["run"]["seed"] == "0" and meta["run"]["capture"] == "physics" and "pybullet" in meta["versions"]


def _payloads(path) -> list[tuple[str, str, int, bytes]]:
    """Every message of a log as written: (topic, schema, log time, bytes), in file order."""
    from mcap.reader import make_reader

    with open(path, "rb") as stream:
        return [(c.topic, s.name if s else "", m.log_time, m.data) for s, c, m in make_reader(stream).iter_messages()]


WALL_CLOCK = {"run": ("started_utc", "command_line", "log_file"), "timing": None}  # metadata that may differ


def _metadata_without_wall_clock(path) -> dict:
    out = {}
    for name, values in read_metadata(path).items():
        drop = WALL_CLOCK.get(name, ())
        if drop is not None:
            out[name] = {k: v for k, v in values.items() if k not in drop}
    return out


def test_same_seed_same_results(paper_run, tmp_path):
    """Same job and seed: the same outcomes and the same logged payloads byte for byte, images included, whether
    run in a process of its own (as a user runs it) or in this one after other solves (a run starts cold)."""
    _, first, out = paper_run
    inside = tmp_path / "inside.mcap"
    result = run_job(PAPER, inside, RunOptions(seed=0))
    assert [p.to_dict() for p in result.parts] == first["parts"]
    again = tmp_path / "again.mcap"
    proc = cell_process("run", PAPER, "-o", again, "--json", "--seed", "0")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["parts"] == first["parts"]
    reference = _payloads(out)
    assert len(reference) > 1000 and any(topic == "/camera/image" for topic, *_ in reference)
    for other in (inside, again):
        got = _payloads(other)
        assert len(got) == len(reference)
        differing = [a[:3] for a, b in zip(reference, got) if a != b]
        assert not differing, differing[:5]
        assert read_attachments(other) == read_attachments(out)
        assert _metadata_without_wall_clock(other) == _metadata_without_wall_clock(out)
    # and a different seed is a different run (the check can fail)
    other_seed = tmp_path / "seed1.mcap"
    run_job(PAPER, other_seed, RunOptions(seed=1, images=False))
    assert [m for m in _payloads(other_seed) if m[0] == "/learning"] != [m for m in reference if m[0] == "/learning"]


def test_existing_log_needs_force(paper_run, tmp_path, capsys):
    out = tmp_path / "taken.mcap"
    out.write_bytes(b"mine")
    code, stdout, err = run_cli(capsys, "run", PAPER, "-o", str(out))
    assert code == 2 and out.read_bytes() == b"mine"
    assert err.strip().count("\n") == 0 and "--force" in err and "Traceback" not in err


def test_bad_job_is_one_line_exit_2(tmp_path, capsys):
    code, _, err = run_cli(capsys, "run", str(tmp_path / "missing.yaml"), "-o", str(tmp_path / "x.mcap"))
    assert code == 2 and "file not found" in err and err.strip().count("\n") == 0
    assert not (tmp_path / "x.mcap").exists()


def test_interrupted_run_leaves_a_readable_log(tmp_path):
    out = tmp_path / "cut.mcap"

    def progress(event, **info):
        if event == "trial" and info["trial"].index == 2:
            raise KeyboardInterrupt

    result = run_job(PAPER, out, RunOptions(images=False), progress=progress)
    assert result.interrupted and not result.success
    topics = defaultdict(int)
    for m in iter_log(out):
        topics[m.topic] += 1
    assert topics["/learning"] == 2 and topics["/arm/state"] > 500 and topics["/summary"] == 1
    assert read_summary(out) is not None
    events = [m.message.message for m in iter_log(out, topics=["/events"])]
    assert any("interrupted" in e for e in events)


def _project_copy(tmp_path: Path, capture: str) -> Path:
    """A copy of the paper's cell and block with ``capture`` set; returns its paper_throw job."""
    for folder in ("parts", "layouts", "tasks"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    layout = tmp_path / "layouts" / "paper_cell.yaml"
    layout.write_text(layout.read_text().replace("capture: physics", f"capture: {capture}"))
    return tmp_path / "tasks" / "paper_throw.yaml"


def test_ideal_capture_is_selectable_in_the_layout(tmp_path):
    job = _project_copy(tmp_path, "ideal")
    result = run_job(job, tmp_path / "ideal.mcap", RunOptions(images=False))
    assert result.capture == "ideal" and result.success
    (part,) = result.parts
    assert part.details["captured_at_s"] is not None  # held on its first touch of the nest
    assert part.position_error < 3e-3  # where it first touched: within a catch gap of the goal
    assert read_metadata(tmp_path / "ideal.mcap")["run"]["capture"] == "ideal"


@pytest.mark.parametrize("job, targets", [
    ("sort_three.yaml", ["pallet_A[0]", "pallet_B[0]", "pallet_C[0]"]),
    ("assemble_ht.yaml", ["inverted_t", "h_on_t"]),  # the H and T from their mesh files (issue 15)
    ("sort_mixed.yaml", ["pallet_wedges[0]", "pallet_wedges[1]", "pallet_nuts[0]", "pallet_blocks[0]", "pallet_blocks[1]",
                         "pallet_nuts[1]"]),  # blocks, CoACD-decomposed nuts and wedges from a seeded random feed
])
def test_paper_jobs_place_every_part(job, targets, tmp_path):
    result = run_job(ROOT / "tasks" / job, tmp_path / "job.mcap", RunOptions(images=False))
    assert result.success, [p.reason for p in result.parts]
    assert [p.target for p in result.parts] == targets
    for p in result.parts:
        assert p.collision is None and p.position_error < 5e-3 and p.angle_error < np.radians(2.0)

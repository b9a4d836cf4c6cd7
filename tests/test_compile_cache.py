"""The compile cache (:mod:`cell.task.compile.cache`): read back, not compiled; an edit recompiles what it touches;
nothing read is trusted.

"Not compiled" is asserted on the planner's own entry points (the flight inverse, the phase-plane program),
in this process (one scoring worker), never on a time.
"""

from __future__ import annotations

import json
import shutil
import warnings
from collections import OrderedDict

import numpy as np
import pytest

from cell.task import compile_job, load_job
from cell.task.compile.cache import CacheWarning, CompileCache, decode, encode
from cell.task.compile.compiler import CompileOptions
from cell.task.compile.output import job_to_dict
from tests.conftest import PAPER_JOB, ROOT, run_cli

ONE = CompileOptions(workers=1)  # the scoring in this process, where the planner's calls are seen


@pytest.fixture
def planner(monkeypatch):
    """Every goal the flight inverse is asked about, and the number of phase-plane programs solved, from here on."""
    import cell.model.flight as flight
    import cell.plan.convex as convex

    seen = {"goals": [], "programs": 0}
    inverse, program = flight._flight_inverse, convex.solve_phase_plane

    def counted_inverse(goal, *a, **k):
        seen["goals"].append(tuple(round(float(v), 9) for v in goal[:3]))
        return inverse(goal, *a, **k)

    def counted_program(*a, **k):
        seen["programs"] += 1
        return program(*a, **k)

    monkeypatch.setattr(flight, "_flight_inverse", counted_inverse)
    monkeypatch.setattr(flight, "_memo", OrderedDict())  # nothing remembered from earlier tests
    monkeypatch.setattr(convex, "solve_phase_plane", counted_program)
    return seen


def goals_of(compiled) -> list[dict]:
    return job_to_dict(compiled)["goals"]


def assert_close(a, b, tol=1e-9, path=""):
    """The same structure, strings equal, numbers within ``tol`` (the last bits a planner's history leaves)."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            assert_close(a[k], b[k], tol, f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_close(x, y, tol, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, abs=tol, nan_ok=True), path
    else:
        assert a == b, path


def test_an_unchanged_job_is_read_back_without_the_planner(tmp_path, planner):
    cache = CompileCache(tmp_path / "cache")
    job = load_job(PAPER_JOB)
    first = compile_job(job, ONE, cache=cache)
    assert not first.cached and planner["programs"] > 0
    planner["goals"].clear()
    planner["programs"] = 0
    again = compile_job(load_job(PAPER_JOB), ONE, cache=cache)
    assert again.cached and planner == {"goals": [], "programs": 0}
    assert goals_of(again) == goals_of(first)  # every number, to the last bit
    assert again.goals[0].plan.trajectory.ctrl.tolist() == first.goals[0].plan.trajectory.ctrl.tolist()


def test_cell_compile_uses_the_cache_unless_told_not_to(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("CELL_CACHE_DIR", str(tmp_path / "cache"))
    code, out, _ = run_cli(capsys, "compile", PAPER_JOB, "--json")
    assert code == 0 and json.loads(out)["cached"] is False
    names = sorted(p.name.split("-")[0] for p in (tmp_path / "cache").glob("*.json")
                   if not p.name.startswith("mesh-"))  # (the mesh cache's entries share the folder)
    assert names == ["goal", "job"] and (tmp_path / "cache" / ".gitignore").read_text().splitlines()[-1] == "*"
    code, again, _ = run_cli(capsys, "compile", PAPER_JOB, "--json")
    first, second = json.loads(out), json.loads(again)
    assert code == 0 and second["cached"] is True and second["goals"] == first["goals"]
    code, fresh, _ = run_cli(capsys, "compile", PAPER_JOB, "--json", "--no-cache")
    assert code == 0 and json.loads(fresh)["cached"] is False
    code, table, _ = run_cli(capsys, "compile", PAPER_JOB)
    assert code == 0 and "read from the compile cache" in table


@pytest.mark.slow
def test_moving_one_nest_plans_that_nest_only(tmp_path, planner):
    for folder in ("tasks", "layouts", "parts"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    job_file, layout = tmp_path / "tasks" / "sort_three.yaml", tmp_path / "layouts" / "paper_cell.yaml"
    cache = CompileCache(tmp_path / "cache")
    before = compile_job(load_job(job_file), ONE, cache=cache)
    text = layout.read_text()
    moved = text.replace("pose: {x_mm: -494.8492, y_mm: 125.1508, angle_deg: -45}",
                         "pose: {x_mm: -495.8492, y_mm: 125.1508, angle_deg: -45}")  # pallet_C, 1 mm to the left
    assert moved != text
    layout.write_text(moved)
    planner["goals"].clear()
    edited = load_job(job_file)
    after = compile_job(edited, ONE, cache=cache)
    assert not after.cached
    by_target = {g.target: g for g in after.goals}
    old = {g.target: g for g in before.goals}
    c = by_target["pallet_C[0]"]
    assert (c.x, c.y, c.phi) != (old["pallet_C[0]"].x, old["pallet_C[0]"].y, old["pallet_C[0]"].phi)
    assert planner["goals"] and set(planner["goals"]) == {tuple(round(v, 9) for v in (c.x, c.y, c.phi))}
    for name in ("pallet_A[0]", "pallet_B[0]"):  # their goals did not move: nothing of theirs was planned again
        assert (by_target[name].x, by_target[name].ydot) == (old[name].x, old[name].ydot)
    # and what the cache gave is what compiling the edited job from scratch gives
    assert_close(job_to_dict(after)["goals"], job_to_dict(compile_job(edited, ONE))["goals"])


@pytest.mark.parametrize("damage", ["flipped byte", "cut short", "other code", "not our type"])
def test_a_corrupt_or_foreign_entry_is_ignored_with_a_warning(tmp_path, damage):
    cache = CompileCache(tmp_path / "cache")
    job = load_job(PAPER_JOB)
    first = compile_job(job, ONE, cache=cache)
    (entry,) = (tmp_path / "cache").glob("job-*.json")
    head, payload = entry.read_bytes().split(b"\n", 1)
    header = json.loads(head)
    if damage == "flipped byte":
        i = payload.index(b"pallet_A")
        payload = payload[:i] + b"q" + payload[i + 1:]
    elif damage == "cut short":
        payload = payload[: len(payload) // 2]
    elif damage == "other code":
        header["code"] = "0" * 32
    else:  # a well-formed entry (its digest right) that names a type the cache never writes: never constructed
        import hashlib

        payload = json.dumps({"__type__": "Popen", "fields": {"args": ["rm", "-rf", "/"]}}).encode()
        header["sha256"] = hashlib.sha256(payload).hexdigest()
    entry.write_bytes(json.dumps(header).encode() + b"\n" + payload)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = compile_job(load_job(PAPER_JOB), ONE, cache=cache)
    ours = [w for w in caught if issubclass(w.category, CacheWarning)]
    assert len(ours) == 1 and str(entry) in str(ours[0].message)
    assert not again.cached and goals_of(again) == goals_of(first)  # compiled again (from the goal's entry)
    assert compile_job(load_job(PAPER_JOB), ONE, cache=cache).cached  # and the entry written anew


def test_the_codec_gives_back_every_number_and_builds_only_its_own_types(paper_plan):
    back = decode(json.loads(json.dumps(encode(paper_plan), allow_nan=True)))
    assert type(back) is type(paper_plan) and back.status is paper_plan.status
    assert back.trajectory.ctrl.tolist() == paper_plan.trajectory.ctrl.tolist()
    assert np.array_equal(back.samples.tau, paper_plan.samples.tau) and back.margins == paper_plan.margins
    assert back.binding == paper_plan.binding and back.certificate == paper_plan.certificate
    for bad in ({"__type__": "PlanResult", "fields": {"status": "optimal"}}, {"__type__": "Popen", "fields": {}},
                {"__enum__": "Enum", "value": 1}, {"what": 1}):
        with pytest.raises(ValueError):
            decode(bad)

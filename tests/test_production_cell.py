"""The production cell: parts loaded from the conveyor in the plant, cycles on one clock, throughput and the queue.

A run of the paper's sorting demo at its conveyor's rate is checked against its own log (every part's arrival,
loading, release and landing on /events, the arm's angle continuous through every phase, the cycles' phases
adding up), a job whose conveyor outruns the arm stops with the rate the cell can sustain, and the loading
itself is checked in PyBullet: set down in pose, or misloaded by as much as the carrier missed.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from cell.log.read import iter_log
from cell.run import RunOptions, format_table, run_job
from cell.run.conveyor import Queue
from cell.run.result import PartFailure
from cell.run.throughput import PHASES

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def sorting(tmp_path_factory):
    out = tmp_path_factory.mktemp("cell") / "sort_three.mcap"
    result = run_job(ROOT / "tasks" / "sort_three.yaml", out, RunOptions(images=False))
    return result, list(iter_log(out))


def test_the_sorting_demo_keeps_up_with_its_conveyor(sorting):
    result, _ = sorting
    assert result.success, [p.reason for p in result.parts]
    tp = result.throughput
    assert tp.longest_queue == 0 and tp.overflow is None and len(tp.parts) == 3
    assert tp.sustainable_per_min >= 30.0  # the goal on the paper's arm (TossingBot: 8.3/min)
    assert tp.arrival_rate_per_min is None and f"at the conveyor's {tp.conveyor_rate_per_min:g}/min" in tp.line()
    period = 60.0 / tp.conveyor_rate_per_min
    for k, c in enumerate(tp.parts):
        assert c.arrival == pytest.approx(tp.start + k * period, abs=1e-9)
        assert c.start == pytest.approx(c.arrival, abs=1e-6) and c.phases["wait"] == pytest.approx(0.0, abs=1e-6)
        assert all(c.phases[p] > 0 for p in ("load", "carry", "throw", "brake", "return"))
        assert sum(c.phases[p] for p in PHASES if p != "wait") == pytest.approx(c.cycle, abs=1e-6)
    assert tp.parts_per_min <= tp.conveyor_rate_per_min * len(tp.parts) / (len(tp.parts) - 1) + 1e-9
    assert 0 < tp.utilisation < 1
    d = result.to_dict()["throughput"]
    assert d["longest_queue"] == 0 and len(d["cycles"]) == 3 and {f"{p}_s" for p in PHASES} <= d["cycles"][0].keys()
    assert "throughput:" in format_table(result) and "sustainable" in format_table(result)


def test_the_log_shows_every_cycle_on_one_clock(sorting):
    result, messages = sorting
    events = [m.message.message for m in messages if m.topic == "/events"]
    for o in (1, 2, 3):
        for word in ("at the belt's end", "production: the carrier takes it", "production: loaded",
                     "production: released", "production: landed on its target"):
            assert any(e.startswith(f"#{o} ") and word in e for e in events), (o, word)
    assert any(e.startswith("teach phase") for e in events) and any(e.startswith("production:") for e in events)
    arm = [(m.log_time, m.message) for m in messages if m.topic == "/arm/state"]
    times = np.array([t for t, _ in arm])
    theta = np.array([a["theta"] for _, a in arm])
    assert np.all(np.diff(times) > 0)  # one clock, never back
    assert np.max(np.abs(np.diff(theta))) < math.radians(0.5)  # continuous: no jump between cycles
    assert times[-1] * 1e-9 >= result.throughput.end - 1e-3
    phases = {a["phase"] for _, a in arm}
    assert {"wait", "load", "carry", "dwell", "motion", "brake", "return", "hold"} <= phases
    cycles = [m.message for m in messages if m.topic == "/cycle"]
    assert [c["order"] for c in cycles] == [1, 2, 3]
    assert all(b["start_s"] >= a["end_s"] - 1e-9 for a, b in zip(cycles, cycles[1:]))  # one part at a time


def _project(tmp_path: Path, buffer: int, feed=None) -> Path:
    for sub in ("parts", "layouts", "tasks"):
        shutil.copytree(ROOT / sub, tmp_path / sub)
    layout = tmp_path / "layouts" / "paper_cell.yaml"
    text = layout.read_text()
    assert "  buffer: 4 " in text
    layout.write_text(text.replace("  buffer: 4 ", f"  buffer: {buffer} "))
    job = tmp_path / "tasks" / "sort_three.yaml"
    if feed is not None:
        text = job.read_text()
        a, b = text.index("feed:"), text.index("sort:")
        job.write_text(text[:a] + feed + text[b:])
    return job


def test_a_conveyor_that_outruns_the_arm_stops_with_the_rate_the_cell_sustains(tmp_path):
    feed = ("feed:\n  sequence:\n" + "".join(f"    - {{part: block, pose: flat, arrive_s: {t}}}\n" for t in (0, 0.1, 0.2)))
    job = _project(tmp_path, 1, feed)
    result = run_job(job, tmp_path / "fast.mcap", RunOptions(images=False))
    assert not result.success
    tp = result.throughput
    assert tp.overflow is not None and "outruns the arm" in tp.overflow and "sustains" in tp.overflow
    sustained = float(tp.overflow.split("sustains ")[1].split(" ")[0])
    assert sustained == pytest.approx(60.0 / tp.parts[0].cycle, rel=2e-3)  # one cycle seen: its rate
    assert tp.longest_queue == 2  # the two that arrived while the first was thrown
    # the table names the rate the parts came at (the feed's arrive_s: 3 in 0.2 s), not the layout's
    assert tp.arrival_rate_per_min == pytest.approx(600.0) and "at the feed's arrivals (600/min)" in tp.line()
    assert result.parts[0].success
    assert [p.failure for p in result.parts[1:]] == [PartFailure.CONVEYOR_OVERFLOW] * 2
    assert all(tp.overflow in p.reason for p in result.parts[1:])


def test_the_queue_counts_who_waits():
    q = Queue({1: 0.0, 2: 0.1, 3: 0.2, 4: 5.0}, {1: 0.0, 2: 1.3, 3: 2.6, 4: 5.0})
    assert q.waiting(0.0) == [] and q.waiting(0.15) == [2] and q.waiting(0.25) == [2, 3] and q.waiting(1.5) == [3]
    assert q.longest() == (2, 0.2)


def test_a_part_is_loaded_in_pose_or_reported_misloaded(paper_cell):
    from cell.run import scene3d
    from cell.run.conveyor import ConveyorSpec
    from cell.sim.cell_world import CellContents, CellWorld
    from cell.sim.loading import load_part
    from cell.task.compile.job import load_job

    job = load_job(ROOT / "tasks" / "sort_three.yaml")
    conveyor = ConveyorSpec.of(job.layout)
    contents = CellContents(scene3d.static_bodies(job.scene), ())
    model = paper_cell.model
    got = {}
    for error_mm in (0.0, 1.0, 2.5):
        spec = dataclasses.replace(paper_cell.spec, loading=dataclasses.replace(paper_cell.spec.loading,
                                                                               placement_error=error_mm * 1e-3))
        with CellWorld(spec, paper_cell.body, contents) as world:
            got[error_mm] = load_part(world, conveyor.belt, conveyor.load_angle, 0.28, model.torque_form(0.28))
    assert not got[0.0].misloaded and got[0.0].distance < 0.2e-3 and abs(got[0.0].offset[2]) < math.radians(0.05)
    # set down 1 mm out: it stays there (the plate's friction holds it), out of pose by as much
    assert got[1.0].misloaded and got[1.0].offset[0] == pytest.approx(1.0e-3, abs=0.25e-3) and "mm along the arm" in got[1.0].detail
    # 2.5 mm out, past the 2 mm gap: it comes down on the outer stopper's edge, slips off it against the stopper
    assert got[2.5].misloaded and got[2.5].offset[0] == pytest.approx(2.0e-3, abs=0.1e-3)
    # the arm waited at the load pose all along
    for r in got.values():
        assert np.max(np.abs(r.theta - conveyor.load_angle)) < math.radians(0.2)


def test_a_part_misloaded_in_production_is_reported_and_not_thrown(tmp_path):
    """Taught on a carrier that sets parts down in place, produced on one that sets them 1 mm out (twice the
    misload tolerance): the part settles out of pose, is reported with how far off, and is not thrown."""
    from cell.log import McapLog
    from cell.run.emit import RunLogger
    from cell.run.orchestrate import JobRun
    from cell.sim.settings import plant_spec
    from cell.task.compile.compiler import compile_job
    from cell.task.compile.job import load_job

    job = load_job(ROOT / "tasks" / "paper_throw.yaml")
    compiled, spec = compile_job(job), plant_spec(job.layout)
    out = tmp_path / "misload.mcap"
    with McapLog(out) as log:
        run = JobRun(job, compiled, RunLogger(log, spec, images=False), RunOptions(images=False), spec=spec)
        (goal,) = compiled.goals
        run.teach_goal(goal)
        run.teach_end = run.clock
        run.spec = dataclasses.replace(spec, loading=dataclasses.replace(spec.loading, placement_error=1e-3))
        run.produce_all(compiled.goals)
    outcome = run.outcomes[goal.order]
    assert not outcome.success and outcome.failure == PartFailure.MISLOADED
    loading = outcome.details["loading"]
    assert loading["misloaded"] and loading["offset_mm"] == pytest.approx(1.0, abs=0.25)
    assert outcome.reason.startswith("misloaded: ") and "mm along the arm" in outcome.reason
    (cycle,) = run.throughput.parts
    assert cycle.misloaded and cycle.phases["load"] > 0 and "throw" not in cycle.phases
    messages = list(iter_log(out))
    assert not [m for m in messages if m.topic == "/plan" and m.message["throw"] == "production"]  # never thrown
    assert not [m for m in messages if m.topic == "/arm/state" and m.log_time * 1e-9 > cycle.start
                and m.message["phase"] in ("carry", "motion", "brake")]
    assert any(m.topic == "/events" and "misloaded" in m.message.message and "not thrown" in m.message.message
               for m in messages)

"""What a viewer seeking to time t shows: the whole cell, the arm at its angle, every part where it is.

Foxglove and Lichtblick clear the 3-D scene on a seek and fill it again with
the latest message of each topic at or before t (``getBackfillMessages`` of
their MCAP sources) and the transforms up to t (``/tf`` is preloaded); see
:mod:`cell.run.emit`. This test rebuilds that view from a real log of the
paper's two jobs, at an instant of every phase of the cell's cycle (loading,
carry, rest at the start, throw, brake, return, waiting for a part) in the
teach phase and in production, and checks it against the run's own record:
the bodies of the job's scene, the joint angle on ``/arm/state``, the part
on the arm at the planned radius while it is carried and thrown, in flight
among its camera markers after release, the parts waiting at the belt's end
on the belt, the parts placed within the landing tolerance of their goals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cell.log.read import iter_log
from cell.model import frames
from cell.run import RunOptions, run_job
from cell.run.scene3d import static_bodies
from cell.task.compile.job import load_job
from cell.task.files.units import MM

ROOT = Path(__file__).resolve().parents[1]
SEEKS = ("sort_three", "assemble_ht")
SCENE = ("/scene/cell", "/scene/arm", "/scene/parts", "/scene/flights")
ALL, MATCHING_ID = 1, 0  # foxglove.SceneEntityDeletion.Type
PHASES = ("load", "carry", "dwell", "motion", "brake", "return", "hold", "wait")


@pytest.fixture(scope="module", params=SEEKS)
def run_log(request, tmp_path_factory):
    job = ROOT / "tasks" / f"{request.param}.yaml"
    out = tmp_path_factory.mktemp("seek") / f"{request.param}.mcap"
    result = run_job(job, out, RunOptions(images=False))
    assert result.success, [p.reason for p in result.parts]
    return request.param, load_job(job), list(iter_log(out))


def apply_scene(shown: dict, update) -> None:
    """A foxglove.SceneUpdate applied as the viewer does: its deletions first, then its entities by id."""
    for d in update.deletions:
        if d.type == ALL:
            shown.clear()
        elif d.type == MATCHING_ID:
            shown.pop(d.id, None)
    for e in update.entities:
        shown[e.id] = e


def seen_after_seek(messages, t_ns: int):
    """(entities by id, transforms by child frame, latest message by topic) a viewer shows after seeking to t."""
    latest, tf = {}, {}
    for m in messages:  # in log-time order
        if m.log_time > t_ns:
            break
        latest[m.topic] = m
        if m.topic == "/tf":  # preloaded: every transform up to t
            tf.update({tr.child_frame_id: tr for tr in m.message.transforms})
    shown = {}
    for topic in SCENE:
        if topic in latest:
            entities = {}
            apply_scene(entities, latest[topic].message)
            shown.update(entities)
    return shown, tf, latest


def seen_while_playing(messages, t_ns: int) -> dict:
    """The entities a viewer shows having played from the start to t: every scene message applied in order."""
    by_topic = {topic: {} for topic in SCENE}
    for m in messages:
        if m.log_time > t_ns:
            break
        if m.topic in by_topic:
            apply_scene(by_topic[m.topic], m.message)
    return {k: v for shown in by_topic.values() for k, v in shown.items()}


def _world_pose(tf: dict, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """(p (3,), R (3, 3)) of a frame in the world, along its chain of transforms."""
    p, R = np.zeros(3), np.eye(3)
    seen = set()
    while frame != "world":
        assert frame in tf and frame not in seen, f"frame {frame} does not reach the world"
        seen.add(frame)
        tr = tf[frame]
        R_pc = frames.matrix_from_quaternion([tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w])
        t = np.array([tr.translation.x, tr.translation.y, tr.translation.z])
        p, R = R_pc @ p + t, R_pc @ R
        frame = tr.parent_frame_id
    return p, R


def seek_times(messages) -> list[int]:
    """An instant in the middle of the first run of every arm phase, in the teach phase and in production."""
    runs, last = {}, None
    for m in messages:
        if m.topic != "/arm/state":
            continue
        key = (m.message["phase"], m.message["throw"] == "production" or m.message["throw"] == "wait")
        if key != last:
            runs.setdefault(key, []).append([m.log_time, m.log_time])
            last = key
        runs[key][-1][1] = m.log_time
    return sorted((a + b) // 2 for spans in runs.values() for a, b in spans[:1])


def test_a_seek_shows_the_whole_cell_as_it_is(run_log):
    name, job, messages = run_log
    statics = {f"{b.kind}/{b.name}" for b in static_bodies(job.scene)}
    fixtures = {f"fixture/{f.name}" for f in job.scene.fixtures}
    assert statics >= {f"pallet/{p.name}" for p in job.scene.pallets} and statics
    goals = {m.message["order"]: m.message for m in messages if m.topic == "/job/goals"}
    cycles = {m.message["order"]: m.message for m in messages if m.topic == "/cycle"}
    placed = {m.message["order"] for m in messages if m.topic == "/outcome" and m.message["success"]}
    arm_state = {m.log_time: m.message for m in messages if m.topic == "/arm/state"}
    cv = job.layout.data.conveyor
    belt_end = np.array([cv.end.x_mm, cv.end.y_mm]) * MM
    belt_dir = np.array([np.cos(np.radians(cv.end.angle_deg)), np.sin(np.radians(cv.end.angle_deg))])
    times = seek_times(messages)
    phases_seen = {arm_state[max(k for k in arm_state if k <= t)]["phase"] for t in times}
    assert {"load", "carry", "dwell", "motion", "brake", "return"} <= phases_seen, phases_seen
    for t_ns in times:
        t_s = t_ns * 1e-9
        shown, tf, latest = seen_after_seek(messages, t_ns)
        where = f"{name} t = {t_s:.3f} s"
        assert shown.keys() == seen_while_playing(messages, t_ns).keys(), f"{where}: seeking ≠ playing"
        state = latest["/arm/state"].message
        arrived = {o for o, c in cycles.items() if c["arrival_s"] <= t_s + 1e-9}
        expected = statics | fixtures | {"arm"} | {f"part/{o}" for o in arrived}
        if state["throw"].startswith("trial"):
            expected |= {f"teach/{state['order']}"}
        assert expected <= shown.keys(), f"{where}: missing {sorted(expected - shown.keys())}"
        # every body drawn in a frame the transforms place in the world; moving bodies follow their frame
        for e in shown.values():
            if e.frame_id != "world":
                _world_pose(tf, e.frame_id)  # raises when the chain does not reach the world
            assert e.frame_locked == (e.frame_id != "world"), e.id
        assert {tr.child_frame_id for tr in latest["/tf"].message.transforms} == set(tf), "the latest /tf has every frame"

        # the arm at the angle the joint had at that instant
        t_tf = latest["/tf"].log_time
        theta = arm_state[t_tf]["theta"]
        _, R_arm = _world_pose(tf, "arm")
        assert np.allclose(R_arm, frames.rotation_world(theta), atol=1e-9), f"{where}: the arm's angle"

        # parts waiting at the belt's end: on the belt, in line behind its end; parts placed: at their goals
        for o in arrived:
            p = frames.world_to_plane(_world_pose(tf, f"part/{o}")[0])
            if t_s < cycles[o]["start_s"] - 1e-9:
                along = (p - belt_end) @ belt_dir
                assert 0.0 < along < cv.length_mm * MM, f"{where}: part {o} waits {along} m along the belt"
            elif o in placed and t_s >= cycles[o]["end_s"]:
                goal = np.array([goals[o]["x"], goals[o]["y"]])
                assert np.linalg.norm(p - goal) < 5.5e-3, f"{where}: part {o} is {np.linalg.norm(p - goal)} m off"

        # the part of the cycle under way: on the arm at the planned radius while carried and thrown, else flying
        if state["throw"] == "wait":
            continue
        frame = f"teach/{state['order']}" if state["throw"].startswith("trial") else f"part/{state['order']}"
        p, _ = _world_pose(tf, frame)
        plan = latest["/plan"].message  # written as the cycle starts, with its loading
        assert plan["order"] == state["order"] and plan["throw"] == state["throw"], where
        if state["phase"] in ("carry", "dwell", "motion"):
            u, _, v = R_arm.T @ p  # arm frame: x along u, z along v
            assert abs(u - plan["plan"]["release"]["radius"]) < 3e-3 and abs(v - plan["plan"]["part"]["d"]) < 3e-3, \
                (where, state["phase"], u, v)
        elif state["phase"] in ("brake", "return"):
            markers = [m for m in messages if m.topic == "/camera/markers" and t_tf - 4e6 <= m.log_time <= t_tf]
            for m in markers:
                centre = np.mean([[q["x"], q["y"]] for q in m.message["points"]], axis=0)
                assert np.linalg.norm(frames.world_to_plane(p) - centre) < 0.05, where


def test_production_flights_stay_and_parts_never_thrown_leave(run_log):
    """At the end: the production flight of every part; the scene topics hold their whole state in each message."""
    name, job, messages = run_log
    end = messages[-1].log_time
    shown, _, latest = seen_after_seek(messages, end)
    orders = {m.message["order"] for m in messages if m.topic == "/outcome"}
    assert {f"flight/{o}/true" for o in orders} <= shown.keys()
    assert {f"part/{o}" for o in orders} <= shown.keys()
    for topic in SCENE:
        for m in (m for m in messages if m.topic == topic):
            assert [d.type for d in m.message.deletions] == [ALL], f"{topic} at {m.log_time}: not a whole state"
    cell = [m for m in messages if m.topic == "/scene/cell"]
    assert len(cell) == 1 and cell[0].log_time == 0  # the latest of its topic at every t

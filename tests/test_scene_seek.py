"""What a viewer seeking to time t shows: the whole cell, the arm at its angle, every part where it is.

Foxglove and Lichtblick clear the 3-D scene on a seek and fill it again with
the latest message of each topic at or before t (``getBackfillMessages`` of
their MCAP sources) and the transforms up to t (``/tf`` is preloaded); see
:mod:`cell.run.emit`. This test rebuilds that view from a real log of the
paper's two jobs and checks it against the run's own record: the bodies of
the job's scene, the joint angle on ``/arm/state``, the parts placed within
the landing tolerance of their compiled goals, the part on the arm at the
planned radius, the part in flight among its camera markers.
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

ROOT = Path(__file__).resolve().parents[1]
SEEKS = {"sort_three": (1.0, 5.0, 9.0), "assemble_ht": (1.0, 5.0, 8.0)}
SCENE = ("/scene/cell", "/scene/arm", "/scene/parts", "/scene/flights")
ALL, MATCHING_ID = 1, 0  # foxglove.SceneEntityDeletion.Type


@pytest.fixture(scope="module", params=sorted(SEEKS))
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


def test_a_seek_shows_the_whole_cell_as_it_is(run_log):
    name, job, messages = run_log
    statics = {f"{b.kind}/{b.name}" for b in static_bodies(job.scene)}
    fixtures = {f"fixture/{f.name}" for f in job.scene.fixtures}
    assert statics >= {f"pallet/{p.name}" for p in job.scene.pallets} and statics
    goals = {m.message["order"]: m.message for m in messages if m.topic == "/job/goals"}
    arm_state = {m.log_time: m.message for m in messages if m.topic == "/arm/state"}
    for t_s in SEEKS[name]:
        t_ns = int(t_s * 1e9)
        shown, tf, latest = seen_after_seek(messages, t_ns)
        assert shown.keys() == seen_while_playing(messages, t_ns).keys(), f"{name} t = {t_s}: seeking ≠ playing"
        current = latest["/plan"].message
        entered = {m.message["order"] for m in messages if m.topic == "/plan" and m.log_time <= t_ns}
        expected = statics | fixtures | {"arm"} | {f"part/{o}" for o in entered} | {f"flight/{current['order']}/planned"}
        assert expected <= shown.keys(), f"{name} t = {t_s}: missing {sorted(expected - shown.keys())}"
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
        assert np.allclose(R_arm, frames.rotation_world(theta), atol=1e-9), f"{name} t = {t_s}: the arm's angle"

        # parts placed before: where their goals are, within the landing tolerance
        for order in entered - {current["order"]}:
            p, _ = _world_pose(tf, f"part/{order}")
            goal = frames.plane_to_world(np.array([goals[order]["x"], goals[order]["y"]]))
            assert np.linalg.norm(p - goal) < 5.5e-3, f"{name} t = {t_s}: part {order} is {np.linalg.norm(p - goal)} m off"

        # the part of the throw under way: on the arm at the planned radius, or in flight among its markers
        p, _ = _world_pose(tf, f"part/{current['order']}")
        state = arm_state[t_tf]
        if state["throw"] == current["throw"] and state["phase"] != "brake":
            u, _, v = R_arm.T @ p  # arm frame: x along u, z along v
            plan = current["plan"]
            assert abs(u - plan["release"]["radius"]) < 3e-3 and abs(v - plan["part"]["d"]) < 3e-3, (name, t_s, u, v)
        else:
            markers = [m for m in messages if m.topic == "/camera/markers" and t_tf - 4e6 <= m.log_time <= t_tf]
            for m in markers:
                centre = np.mean([[q["x"], q["y"]] for q in m.message["points"]], axis=0)
                assert np.linalg.norm(frames.world_to_plane(p) - centre) < 0.05, (name, t_s)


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

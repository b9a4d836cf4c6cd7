"""The production throw in a cell: contacts in flight are collisions naming both bodies; capture models."""

from __future__ import annotations

import numpy as np
import pytest

from cell.run.sim_thrower import command_from_plan
from cell.model import frames
from cell.run.scene3d import WorldPose, goal_pose_world, rect_box
from cell.run.verdict import LandingTolerance, judge
from cell.sim.cell_world import CellContents, StaticBody, cell_plant
from cell.sim.landing import run_production
from cell.sim.settings import part_body
from cell.task.geometry.planar import Pose2
from conftest import PAPER_GOAL


@pytest.fixture(scope="module")
def paper(paper_cell, paper_plan):
    """The shipped cell (the block flat, its first pose) and the plan of the paper's goal."""
    return paper_cell, paper_plan


def _throw(paper, statics, targets, capture="physics", settle=0.3):
    cell, result = paper
    plant = cell_plant(cell.spec, cell.body, CellContents(statics=tuple(statics)))
    command = command_from_plan(result, cell.model, result.release.flight_time + settle)
    with plant:
        return run_production(plant.world, command, targets, capture)


def test_a_body_in_the_flight_is_a_collision_with_both_names_and_the_time(paper):
    cell, result = paper
    part = cell.part
    # a 20 mm post at the flight's midpoint (the nominal flight passes (0.13, 0.37) m at ~0.12 s)
    post = StaticBody("post", "obstacle", (rect_box(Pose2(0.13, 0.37, 0.0), (-0.01, 0.01, -0.01, 0.01)),))
    prod = _throw(paper, [post], {"pallet_A"})
    goal = goal_pose_world(*PAPER_GOAL[:3], part.pose("flat"))
    landing = judge(prod, "#1 block", {"pallet_A"}, goal, part_body(part, "flat").R_AP, LandingTolerance(5e-3, 0.035, 0.09, 5e-3))
    assert not landing.ok and landing.collision is not None and landing.failure.value == "collision"
    assert landing.collision.startswith("#1 block hit post at ")
    t = float(landing.collision.split(" at ")[1].split(" s")[0])
    assert 0.05 < t < result.release.flight_time
    assert "collision in flight" in landing.reason


def test_ideal_capture_holds_the_part_where_it_first_touches(paper):
    cell, result = paper
    # a plate just above the goal: the block's top corner (28 mm above its CoM at 150°) touches it near the apex
    X = Pose2(0.0, 0.4 + 0.025, 0.0)
    plate = StaticBody("catcher", "pallet", (rect_box(X, (-0.1, 0.1, 0.0, 0.005)),))
    prod = _throw(paper, [plate], {"catcher"}, capture="ideal")
    assert np.isfinite(prod.captured_at)
    i = int(np.searchsorted(prod.trial.t, prod.captured_at))
    p_held = prod.trial.position_W[i + 2]
    assert np.allclose(prod.trial.position_W[-1], p_held, atol=1e-9)  # not moved since
    first = prod.first_contact({"catcher"}, after=prod.flight_start)
    assert first is not None and abs(first.start - prod.captured_at) < 1e-9


def test_world_pose_errors_split_plane_turn_from_tilt():
    R_AP = np.eye(3)
    a = WorldPose(np.zeros(3), frames.part_rotation(0.3, R_AP))
    b = WorldPose(np.array([0.003, 0.0, 0.004]), frames.part_rotation(0.3 + np.radians(1.0), R_AP))
    d, phi, tilt = a.error_to(b, R_AP)
    assert d == pytest.approx(0.005) and phi == pytest.approx(np.radians(1.0)) and tilt == pytest.approx(0.0, abs=1e-9)
    yaw = np.array([[np.cos(0.05), -np.sin(0.05), 0], [np.sin(0.05), np.cos(0.05), 0], [0, 0, 1]])  # about world z
    c = WorldPose(np.zeros(3), yaw @ a.R)
    _, phi_c, tilt_c = a.error_to(c, R_AP)
    assert tilt_c == pytest.approx(0.05, rel=1e-6)

"""The PyBullet plant against independent truth: free flight, mass properties, frames, settings."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from cell.model import frames
from cell.sim.part import box_union, collision_pieces, marker_positions
from cell.sim.world import World
from cell.task import load_layout, load_part, throw_model


def test_frames_round_trip():
    R_AP = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # any proper rotation
    for phi in (-2.5, -0.3, 0.0, 0.7, 3.0):
        R = frames.part_rotation(phi, R_AP)
        assert frames.part_angle(R, R_AP) == pytest.approx(phi)
        q = frames.quaternion_from_matrix(R)
        np.testing.assert_allclose(frames.matrix_from_quaternion(q), R, atol=1e-12)
        assert frames.out_of_plane_tilt(R, R_AP) == pytest.approx(0.0, abs=1e-7)
    # CCW in the paper's plane is a right-hand rotation about world −y: x turns toward z
    np.testing.assert_allclose(frames.rotation_world(np.pi / 2) @ [1.0, 0, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(frames.plane_to_world([0.3, 0.4]), [0.3, 0.0, 0.4])
    np.testing.assert_allclose(frames.arm_to_plane(np.pi / 2, [1.0, 0.0]), [0.0, 1.0], atol=1e-15)


def test_free_flight_is_the_closed_form_ballistic_to_the_integrators_error(paper_trial):
    """After separation the part is a free body: x and φ linear, y a parabola.

    PyBullet integrates semi-implicitly (velocity first), so y after n steps is
    the parabola lowered by exactly ½ g Δt t — the integrator's error, and no more.
    """
    _, record = paper_trial
    dt, g = record.time_step, 9.81
    k0 = record.release_index + int(round(record.separation.time_after_release / dt)) + 2
    x0, y0, phi0, vx, vy, w = record.state[k0]
    t = record.t[k0:] - record.t[k0]
    s = record.state[k0:]
    np.testing.assert_allclose(s[:, 0], x0 + vx * t, atol=1e-9)
    np.testing.assert_allclose(s[:, 1], y0 + vy * t - 0.5 * g * t**2 - 0.5 * g * dt * t, atol=1e-9)
    np.testing.assert_allclose(s[:, 2], phi0 + w * t, atol=1e-9)
    np.testing.assert_allclose(s[:, 3], vx, atol=1e-12)  # no damping: PyBullet's default 0.04 would slow it
    np.testing.assert_allclose(s[:, 5], w, atol=1e-9)
    assert t[-1] > 0.2  # a whole flight was checked


def test_the_part_stays_in_the_plane_without_a_planar_joint(paper_trial):
    _, record = paper_trial
    assert record.out_of_plane < 2e-5  # m
    assert record.tilt < 1e-3  # rad


def test_the_paper_throw_is_held_and_released_cleanly(paper_trial):
    result, record = paper_trial
    assert record.grasp.state == "held"
    # the plate carries the centripetal load; the part leaves without touching the outer stopper
    assert np.all(record.force_outer == 0)
    assert record.separation.time_after_release <= 2 * record.time_step
    assert abs(record.separation.spin_change) < 0.01
    # the PD (plus feed-forward) lags the plan by a few mrad at the release: a real, small mismatch
    i = record.release_index
    assert 1e-4 < abs(record.theta[i] - result.release.theta) < 0.02
    assert record.release_time == pytest.approx(record.motion_start + result.trajectory.duration, abs=1e-12)


def test_mass_properties_are_set_explicitly(paper_cell):
    """PyBullet takes a compound's inertia from its bounding box; the plant sets the true one."""
    spec, body = paper_cell.spec, paper_cell.body
    spec = dataclasses.replace(spec, part_error=dataclasses.replace(spec.part_error, mass_factor=1.3, inertia_factor=0.7))
    with World(spec, body) as world:
        world.build(0.25, 0.0)
        info = world.client.getDynamicsInfo(world.part_id, -1)
        assert info[0] == pytest.approx(body.mass * 1.3)
        np.testing.assert_allclose(info[2], np.diag(body.inertia) * 0.7, rtol=1e-12)
        arm = world.client.getDynamicsInfo(world.arm_id, 0)
        L, t, m = spec.arm.plate_length, spec.arm.plate_thickness, spec.arm.plate_mass
        assert arm[2][1] == pytest.approx(m * (L**2 + t**2) / 12 + spec.arm.extra_inertia)
        # the placed part sits at (r, d) in the arm frame with its resting pose
        p_W, q_W = world.client.getBasePositionAndOrientation(world.part_id)
        assert frames.world_to_plane(np.array(p_W)) == pytest.approx([0.25, spec.arm.thrower_plate_thickness + body.resting.height])


def _h_part_mesh() -> trimesh.Trimesh:
    """An H: a 3 × 3 grid of 10 mm cells without the top and bottom middle ones, 15 mm deep."""
    grid = np.array([[x, y] for y in (0.0, 10, 20, 30) for x in (0.0, 10, 20, 30)]) * 1e-3
    faces = []
    for i, j in [(0, 0), (0, 1), (0, 2), (2, 0), (2, 1), (2, 2), (1, 1)]:
        a, b, c, d = 4 * j + i, 4 * j + i + 1, 4 * (j + 1) + i + 1, 4 * (j + 1) + i
        faces += [[a, b, c], [a, c, d]]
    mesh = trimesh.creation.extrude_triangulation(grid, np.array(faces), 0.015)
    mesh.remove_unreferenced_vertices()
    assert mesh.is_volume
    return mesh


def test_concave_parts_are_unions_of_boxes():
    mesh = _h_part_mesh()
    boxes = box_union(mesh.vertices, mesh.faces)
    assert boxes is not None and len(boxes) >= 3
    assert sum(np.prod(2 * b.half_extents) for b in boxes) == pytest.approx(mesh.volume, rel=1e-12)
    # every box lies inside the H: its centre is inside, and the boxes do not overlap
    from cell.sim.part import winding_number

    centres = np.array([b.center for b in boxes])
    assert np.all(winding_number(centres, mesh.vertices, mesh.faces) > 0.5)
    block = trimesh.creation.box(extents=[0.06, 0.03, 0.03])
    [only] = box_union(block.vertices, block.faces)
    np.testing.assert_allclose(only.half_extents, [0.03, 0.015, 0.015])


@pytest.mark.slow  # CoACD (~0.5 s)
def test_a_slanted_concave_part_is_decomposed_and_a_convex_one_is_its_hull(paper_cell):
    from cell.task.files.mesh import extrude

    body = paper_cell.body
    bracket = extrude(np.array([(0, 0), (60, 0), (60, 12), (26, 12), (12, 26), (12, 40), (0, 40)], float) * 1e-3, 0.03)
    v, faces = bracket.vertices, bracket.faces  # an L with a 45° gusset: concave, slanted faces
    from scipy.spatial import ConvexHull

    from cell.sim.part import pieces_of
    from cell.task.files.pieces_error import measure

    dented = dataclasses.replace(body, vertices=v, faces=faces, pieces=None)
    pieces, boxes = pieces_of(dented)
    assert not boxes and len(pieces) > 1  # CoACD's pieces, not the hull (which would fill the dent)
    error = measure(bracket, tuple(pieces))
    assert error.uncovered_m < 5e-5 and error.hausdorff_m < 1e-3
    kind, built = collision_pieces(dented)  # the same solid, cut into strips for PyBullet's contacts
    assert kind == "hulls" and sum(ConvexHull(p).volume for p in built) == pytest.approx(
        sum(ConvexHull(p).volume for p in pieces), rel=1e-9)
    cone = trimesh.creation.cone(radius=0.02, height=0.03, sections=8)  # convex, slanted: its hull
    pieces, boxes = pieces_of(dataclasses.replace(body, vertices=cone.vertices, faces=cone.faces, pieces=None))
    assert not boxes and len(pieces) == 1 and ConvexHull(pieces[0]).volume == pytest.approx(cone.volume, rel=1e-9)


def test_default_markers_are_the_corners_facing_the_camera(paper_cell):
    body = paper_cell.body
    corners = marker_positions(dataclasses.replace(body, markers=None))
    assert corners.shape == (4, 3)
    w = (body.R_AP @ (corners - body.com).T)[2]
    np.testing.assert_allclose(w, 0.015)  # the face at w = +15 mm looks at the camera (world −y)


def test_the_plant_section_is_converted_to_si(paper_cell):
    spec = paper_cell.spec
    assert spec.sim.time_step == pytest.approx(5e-4) and spec.sim.settle_time == pytest.approx(0.05)
    assert spec.contact.stiffness == pytest.approx(5e4)  # 50 N/mm per contact point
    assert spec.stoppers.inner_clearance == pytest.approx(1e-4) and spec.stoppers.outer_clearance == pytest.approx(2e-3)
    assert spec.camera.noise == pytest.approx(1e-4) and spec.camera.window_start == pytest.approx(0.01)
    assert spec.friction.smoothing_speed == pytest.approx(np.radians(1.0))
    assert spec.arm.stopper_height == pytest.approx(0.002) and spec.arm.inertia == pytest.approx(0.0482794992)
    # every mismatch is on by default
    assert spec.friction.coulomb > 0 and spec.part_error.mass_factor != 1 and spec.part_error.inertia_factor != 1


def test_the_compilers_braked_arm_is_where_the_plants_arm_stops(paper_trial):
    """:class:`cell.task.geometry.braked_arm.BrakedArm` against PyBullet: after the paper's throw the plant's arm comes to rest
    inside the angles the compiler's body covers, at about the time it says; a flight falling back onto it is blocked."""
    from cell.task.geometry.braked_arm import SHORT, BrakedArm
    from cell.task.geometry.clearance import Motion, sweep
    from cell.task.compile.compiler import flying_pieces

    result, record = paper_trial
    layout, part = load_layout(), load_part()
    model = throw_model(layout, part)
    arm = BrakedArm.of(layout, model, 0.003)
    rel = result.release
    t_stop, theta_stop = arm.stop(rel.theta, rel.theta_dot)
    k = int(np.searchsorted(record.t, record.release_time - 1e-9))
    stopped = k + int(np.flatnonzero(record.theta_dot[k:] <= 0.0)[0])
    plant_theta, plant_t = record.theta[stopped], record.t[stopped] - record.release_time
    braking = theta_stop - rel.theta
    assert 0.1 < braking < 0.2  # 9.4 rad/s against ~13 N m on 0.048 kg m²
    assert theta_stop - SHORT * braking <= plant_theta <= theta_stop  # stops a little short of the nominal
    assert abs(plant_t - t_stop) < 3e-3
    assert np.ptp(record.theta[stopped:]) < 2e-3  # and holds there

    # a lob that falls back past the pivot lands on the braked arm; before the arm stops it is not there
    u = (0.2, 7.0, 0.25, 0.6)
    motion = Motion.flight(u, model.d, model.gravity)
    body = arm.body(u)
    report = sweep(flying_pieces(part, "flat"), motion, [body])
    assert report.bodies[0].distance < 0 and report.bodies[0].time > body.after


def test_a_world_interrupted_while_it_builds_closes_quietly(paper_cell, monkeypatch):
    """Ctrl-C inside World.__init__ (before its client exists): the half-built World's __del__ must not raise."""
    import cell.sim.world as world_module

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(world_module, "Client", interrupted)
    with pytest.raises(KeyboardInterrupt):
        World(paper_cell.spec, paper_cell.body)
    half = World.__new__(World)  # what __del__ sees of it
    half.close()
    half.__del__()

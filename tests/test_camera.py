"""The flight camera's least-squares fit recovers a known ballistic flight within its reported error."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cell.sim.camera import Frames, fit_ballistic, frame_poses, observe, project_markers

G = 9.81
LAYOUT = np.array([[-0.025, 0.01], [0.025, 0.01], [0.025, -0.01], [-0.025, -0.01]])  # the block's markers (u, v) [m]
START = np.array([0.20, 0.15, 0.40, -0.9, 2.4, 9.3])  # x, y, φ, ẋ, ẏ, φ̇ at release
T_F = 0.245


def truth(t):
    x0, y0, p0, vx, vy, w = START
    return np.column_stack([x0 + vx * t, y0 + vy * t - 0.5 * G * t**2, p0 + w * t])


def z_true(t_f=T_F):
    x, y, p = truth(np.array([t_f]))[0]
    return np.array([x, y, p, START[4] - G * t_f])


def frames(rng, noise=0.0, drop=0.0, t=None):
    t = np.arange(0.030, T_F + 1e-9, 0.001) if t is None else t
    t = t[rng.random(t.size) >= drop]
    pose = truth(t)
    points = project_markers(pose[:, :2], pose[:, 2], LAYOUT)
    return Frames(t=t, points=points + rng.normal(0.0, noise, points.shape), layout=LAYOUT)


def test_noise_free_frames_give_the_flight_exactly():
    fit = fit_ballistic(frames(np.random.default_rng(0)), T_F)
    assert fit.ok and fit.n_frames == 216
    np.testing.assert_allclose(fit.z, z_true(), atol=1e-10)
    assert fit.gravity == pytest.approx(G, rel=1e-9)
    assert fit.residual_rms < 1e-12
    np.testing.assert_allclose(frame_poses(frames(np.random.default_rng(0)))[:, 2], truth(np.arange(0.030, T_F + 1e-9, 0.001))[:, 2], atol=1e-12)


@pytest.mark.slow
def test_the_fit_is_within_its_standard_error():
    """Over many seeds the errors, in units of the reported standard error, are standard normal."""
    scores, residuals = [], []
    for seed in range(300):
        fit = fit_ballistic(frames(np.random.default_rng(seed), noise=2e-4, drop=0.05), T_F)
        scores.append((fit.z - z_true()) / fit.z_std)
        residuals.append(fit.residual_rms)
    scores = np.array(scores)
    assert np.all(np.abs(scores) < 5)
    np.testing.assert_array_less(np.abs(scores.mean(axis=0)), 0.2)
    assert np.all((0.8 < scores.std(axis=0)) & (scores.std(axis=0) < 1.2)), scores.std(axis=0)
    # the residual is the marker noise (two coordinates each, less the fitted parameters)
    assert np.median(residuals) == pytest.approx(2e-4 * np.sqrt(2), rel=0.1)


def test_the_standard_error_is_small_enough_to_learn_with():
    fit = fit_ballistic(frames(np.random.default_rng(1), noise=2e-4, drop=0.05), T_F)
    assert np.hypot(*fit.z_std[:2]) < 2.5e-3 / 10
    assert fit.z_std[2] < np.radians(0.1) / 2  # ~0.03°: the markers' spread on the 6 cm face sets it
    assert fit.z_std[3] < 0.01 / 10


def test_too_few_frames_is_a_failed_measurement_not_an_exception():
    fit = fit_ballistic(frames(np.random.default_rng(0), t=np.array([0.03, 0.031, 0.032])), T_F)
    assert not fit.ok and np.all(np.isnan(fit.z)) and "only 3 camera frames" in fit.reason


def test_the_camera_samples_the_plant_at_its_rate_in_its_window():
    from cell.run.sim_thrower import command_from_plan
    from cell.plan import plan
    from cell.sim.plant import Plant
    from cell.task import load_layout, load_part, throw_model
    from cell.sim.settings import part_body, plant_spec

    from conftest import PAPER_GOAL

    layout, part = load_layout(), load_part()
    model, spec, body = throw_model(layout, part), plant_spec(layout), part_body(part)
    camera = dataclasses.replace(spec.camera, noise=0.0, drop_probability=0.0)
    result = plan(model, PAPER_GOAL)
    t_f = result.release.flight_time
    with Plant(spec, body) as plant:
        record = plant.throw(command_from_plan(result, model, t_f + 0.005))
    seen = observe(record, body, camera, t_f, np.random.default_rng(0))
    period = np.diff(seen.t)
    np.testing.assert_allclose(period, 1e-3, atol=1e-12)
    assert camera.window_start - 1e-9 <= seen.t[0] < camera.window_start + 1e-3 and t_f - 1e-3 < seen.t[-1] <= t_f
    # without noise the camera sees the true pose, and the fit gives the true z to the model's error
    pose = frame_poses(seen)
    state = record.state_after_release(seen.t)
    np.testing.assert_allclose(pose[:, :2], state[:, :2], atol=1e-6)
    fit = fit_ballistic(seen, t_f)
    z = record.goal_state(t_f)
    assert np.hypot(*(fit.z[:2] - z[:2])) < 1e-5 and abs(fit.z[2] - z[2] - 2 * np.pi * round((fit.z[2] - z[2]) / (2 * np.pi))) < 1e-5
    # PyBullet's semi-implicit Euler flies a parabola under g itself (shifted by ½ g Δt t)
    assert fit.gravity == pytest.approx(9.81, rel=1e-4)

"""The plant reports the dynamic grasp as it really went, against the nominal model's prediction.

High acceleration does not roll the block (M_A's θ̈ coefficient J + m e d − m l_A r
is negative beyond r ≈ 2 cm); coasting at speed does, once the centrifugal
load makes M_A change sign; braking hard during the motion lifts it (N < 0).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cell.model import bspline
from cell.sim.plant import Plant
from cell.sim.throw import ThrowCommand

RADIUS = 0.25  # m


def speed_profile(theta0: float, knots_s, speeds, t_total: float, n: int = 24):
    """B-spline (ctrl, Δt) of a motion from rest whose speed follows ``speeds`` at ``knots_s`` (smoothly)."""
    t = np.linspace(0.0, t_total, 800)
    w = np.interp(t, knots_s, speeds)
    w = np.convolve(np.pad(w, 20, mode="edge"), np.ones(41) / 41, mode="valid")  # round the corners
    w[0] = 0.0
    theta = theta0 + np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))])
    dt = t_total / n
    return bspline.fit(t, theta, n, dt), dt


def throw(model, spec, body, ctrl, dt):
    command = ThrowCommand(ctrl, dt, RADIUS, model.torque_form(RADIUS), record_after_release=0.01)
    with Plant(spec, body) as plant:
        return plant.throw(command)


def nominal(model, ctrl, dt, t_total):
    t = np.linspace(0.0, t_total, 2001)
    th, w, a = bspline.evaluate(ctrl, dt, t)
    return t, model.quantities(RADIUS, th, w, a), a


def test_high_acceleration_holds_the_block(paper_cell):
    model, spec, body = paper_cell.model, paper_cell.spec, paper_cell.body
    ctrl, dt = speed_profile(-0.3, [0.0, 0.04], [0.0, 9.0], 0.04)  # still accelerating at the end
    _, q, a = nominal(model, ctrl, dt, 0.04)
    assert a.max() > 200 and 0.6 * model.arm.torque_max < q["tau"].max() < model.arm.torque_max  # near the limit
    assert q["M_A"].max() < 0 and q["N"].min() > 0  # the model says: held
    record = throw(model, spec, body, ctrl, dt)
    assert record.grasp.state == "held", record.grasp.detail
    assert abs(record.grasp.max_tilt) < np.radians(0.05)


def test_coasting_at_speed_rolls_the_block_about_A(paper_cell):
    model, spec, body = paper_cell.model, paper_cell.spec, paper_cell.body
    # the stoppers hold the block (the outer one 0.1 mm away): only rolling is left to it
    held_by_stoppers = dataclasses.replace(spec, stoppers=dataclasses.replace(spec.stoppers, outer_clearance=1e-4))
    ctrl, dt = speed_profile(-0.6, [0.0, 0.12, 0.2], [0.0, 11.0, 11.0], 0.2)
    t, q, a = nominal(model, ctrl, dt, 0.2)
    t_sign = t[np.argmax(q["M_A"] > 0)]
    assert 0.08 < t_sign < 0.15 and abs(a[t > t_sign + 0.01]).max() < 1.0  # M_A turns positive while coasting
    record = throw(model, held_by_stoppers, body, ctrl, dt)
    assert record.grasp.state == "rolled_A", record.grasp.detail
    assert t_sign < record.grasp.time < t_sign + 0.03  # soon after M_A changed sign
    assert record.grasp.max_tilt < -np.radians(5)  # clockwise relative to the arm: B lifts
    assert "load on A" in record.grasp.detail
    # on the default rubber plate with the outer stopper 2 mm away, friction gives way first
    record = throw(model, spec, body, ctrl, dt)
    assert record.grasp.state == "slipped", record.grasp.detail


def test_braking_hard_during_the_motion_lifts_the_block(paper_cell):
    model, spec, body = paper_cell.model, paper_cell.spec, paper_cell.body
    ctrl, dt = speed_profile(-0.5, [0.0, 0.1, 0.125, 0.16], [0.0, 7.0, 2.0, 2.0], 0.16)
    _, q, _ = nominal(model, ctrl, dt, 0.16)
    assert q["N"].min() < 0
    record = throw(model, spec, body, ctrl, dt)
    assert record.grasp.state == "lifted", record.grasp.detail

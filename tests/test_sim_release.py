"""The real release: a part bearing on the outer stopper is pushed while it rises past the edge.

The plant's spin loss is checked against an independent rigid-body model
written here with scipy: the arm's recorded motion after release drives the
stopper's top edge, which pushes (frictionless, unilateral) on the part's
outer face until the part's bottom rises above it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from cell.run.sim_thrower import command_from_plan
from cell.plan import plan
from cell.sim.plant import Plant
from cell.task import load_layout, load_part, throw_model
from cell.sim.settings import part_body, plant_spec

from conftest import PAPER_GOAL


def pushed_spin(record, spec, body) -> tuple[float, float]:
    """Independent model: (spin change [rad/s], contact time [s]) of the part pushed by the stopper edge."""
    i = record.release_index
    arm = CubicSpline(record.t[i:], record.theta[i:])
    mass = body.mass * spec.part_error.mass_factor
    J = (body.R_AP @ body.inertia @ body.R_AP.T)[2, 2] * spec.part_error.inertia_factor
    l_A, e, g = body.resting.l_A, body.resting.height, spec.gravity
    edge = np.array([record.placement.outer_face, spec.arm.thrower_plate_thickness + spec.arm.stopper_height])

    def stopper_edge(t):
        q, w, a = arm(t), arm(t, 1), arm(t, 2)
        c, s = np.cos(q), np.sin(q)
        E = np.array([c * edge[0] - s * edge[1], s * edge[0] + c * edge[1]])
        zE = np.array([-E[1], E[0]])
        return E, w * zE, a * zE - w * w * E

    def frame(phi):
        return np.array([np.cos(phi), np.sin(phi)]), np.array([-np.sin(phi), np.cos(phi)])

    y0 = record.state[i].copy()  # the part at the commanded release, moving with the arm
    E0, _, _ = stopper_edge(record.t[i])
    u0, _ = frame(y0[2])
    gap0 = (E0 - y0[:2]) @ u0 - l_A  # the contact's compliance: start exactly touching
    gravity = np.array([0.0, -g])

    def rhs(t, y):
        c, phi, v, w = y[:2], y[2], y[3:5], y[5]
        u, n = frame(phi)
        E, dE, ddE = stopper_edge(t)
        s = (E - c) @ n  # where on the face the edge touches (from the CoM, along the part's v)
        lam = 0.0
        if s >= -e:
            gap = (E - c) @ u - l_A - gap0
            dgap = (dE - v) @ u + (E - c) @ (w * n)
            free = (ddE - gravity) @ u + 2 * (dE - v) @ (w * n) - w * w * ((E - c) @ u)
            stiff = 2000.0  # rad/s: Baumgarte stabilisation of the contact
            lam = max(0.0, -(free + 2 * stiff * dgap + stiff**2 * gap) / (1 / mass + s * s / J))
        acc = gravity - lam / mass * u
        return [v[0], v[1], w, acc[0], acc[1], lam * s / J]

    def past_the_edge(t, y):
        E, _, _ = stopper_edge(t)
        return (E - y[:2]) @ frame(y[2])[1] + e

    past_the_edge.terminal = True
    sol = solve_ivp(rhs, (record.t[i], record.t[i] + 0.03), y0, max_step=2e-6, events=past_the_edge, rtol=1e-9, atol=1e-12)
    return float(sol.y[5, -1] - record.theta_dot[i]), float(sol.t[-1] - record.t[i])


@pytest.fixture(scope="module")
def bearing():
    """The paper's throw with the part bearing on the outer stopper (plain plate, 0.1 mm outer gap)."""
    layout, part = load_layout(), load_part()
    model, spec, body = throw_model(layout, part), plant_spec(layout), part_body(part)
    spec = dataclasses.replace(
        spec,
        contact=dataclasses.replace(spec.contact, plate_friction=0.5),
        stoppers=dataclasses.replace(spec.stoppers, outer_clearance=1e-4),
    )
    result = plan(model, PAPER_GOAL)
    with Plant(spec, body) as plant:
        record = plant.throw(command_from_plan(result, model, 0.03))
    return record, spec, body


@pytest.mark.slow
def test_the_stopper_push_matches_an_independent_rigid_body_model(bearing):
    record, spec, body = bearing
    i = record.release_index
    assert record.force_outer[i - 1] > 0.5  # bearing on the outer stopper when the brake comes on
    spin_model, t_model = pushed_spin(record, spec, body)
    spin_plant = record.separation.spin_change
    assert -4.0 < spin_model < -2.0  # ≈ 3 rad/s lost: the 40° the nominal model does not know about
    assert spin_plant == pytest.approx(spin_model, rel=0.15)
    # the push ends when the part's bottom passes the 2 mm edge (the plant's compliance adds a little)
    assert t_model < record.separation.stopper_end < t_model + 0.003


def test_the_push_happens_after_release_only(bearing):
    record, _, _ = bearing
    assert record.grasp.state == "held"
    assert record.separation.plate_end <= 2 * record.time_step  # the brake lifts the part off the plate at once

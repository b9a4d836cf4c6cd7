"""Plant and model on the grasp of one part: a planned throw held to release, and where rolling starts.

Used by ``tests/test_mesh_parts.py`` and ``tools/bench_decompose.py --grasp``.

- :func:`held_throw`: the convex planner's throw to the first of :data:`GOALS` the model can plan (there the
  nominal model says the grasp holds, with margins), thrown on the default plant; its grasp state.
  :func:`held_throws`: the same for every goal of :data:`GOALS` the model plans.
- :func:`rolling_onset`: a deliberately over-fast motion (θ̇ ramped to 11 rad/s in 0.12 s from θ = −0.2 rad,
  then coasting) on a plant whose part is as modelled (no mass or inertia error) and whose plate friction (10)
  does not give way first. The model's M_A is evaluated on the arm's *actual* motion in the plant (θ, θ̇, and θ̈
  by differences); rolling about A starts in the plant when B carries no more load (the plate's centre of
  pressure, from PyBullet's contact forces, at A: B's share below 1 % from then until the grasp is lost).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

GOALS = ((0.42, 0.01, 0.0, -2.8),  # a steep throw into a nest right of the arm (layouts/mixed_cell.yaml)
         (0.0, 0.4, np.radians(150.0), 0.0),  # the paper's goal
         (-0.3, 0.19, np.radians(205.0), -1.0))  # pallet_B of the paper's sorting demo
RADIUS = 0.25  # m, of the over-fast motion
B_UNLOADED = 0.01  # B's share of the plate's load below which B carries nothing


@dataclass(frozen=True)
class Onset:
    """Where rolling starts, by the model and by the plant (s from the motion's start)."""

    t_model: float  # M_A turns positive
    t_plant: float  # B carries no more load
    state: str  # the plant's grasp verdict
    t_lost: float  # when the plant's verdict was reached (tilt 0.25° or slide 0.5 mm)
    M_A_at_rest: float  # N m, the model's M_A at the start (< 0: the part rests)
    M_B_min: float  # N m, the model's smallest M_B (> 0: it does not roll about B)


def _throws(layout, part, spec=None):
    """(goal, the plant's grasp report, or None where the model plans no throw) for each of :data:`GOALS`, lazily."""
    from cell.plan import plan
    from cell.run.sim_thrower import command_from_plan
    from cell.sim.plant import Plant
    from cell.sim.settings import part_body, plant_spec
    from cell.task import throw_model

    model, spec, body = throw_model(layout, part), spec or plant_spec(layout), part_body(part)
    for goal in GOALS:
        result = plan(model, goal)
        if not result.feasible:
            yield goal, None
            continue
        with Plant(spec, body) as plant:  # closed before the yield: a caller may stop at the first
            grasp = plant.throw(command_from_plan(result, model, 0.005)).grasp
        yield goal, grasp


def held_throw(layout, part, spec=None):
    """(goal, the plant's grasp report) of the first goal the model plans; None if it plans none."""
    return next(((goal, grasp) for goal, grasp in _throws(layout, part, spec) if grasp is not None), None)


def held_throws(layout, part, spec=None) -> list[tuple[tuple, str | None]]:
    """(goal, the plant's grasp state, or None where the model plans no throw) for every goal of :data:`GOALS`."""
    return [(goal, None if grasp is None else grasp.state) for goal, grasp in _throws(layout, part, spec)]


def rolling_onset(layout, part) -> Onset:
    from cell.model import bspline
    from cell.sim import spec as sim
    from cell.sim.plant import Plant
    from cell.sim.settings import part_body, plant_spec
    from cell.sim.throw import ThrowCommand
    from cell.task import throw_model

    spec = plant_spec(layout)
    spec = dataclasses.replace(spec, part_error=sim.PartError(1.0, 1.0),
                               contact=dataclasses.replace(spec.contact, plate_friction=10.0))
    model, body = throw_model(layout, part), part_body(part)
    t = np.linspace(0.0, 0.2, 800)
    speed = np.interp(t, [0.0, 0.12, 0.2], [0.0, 11.0, 11.0])
    theta = -0.2 + np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])
    ctrl, dt = bspline.fit(t, theta, 24, 0.2 / 24), 0.2 / 24
    with Plant(spec, body) as plant:
        rec = plant.throw(ThrowCommand(ctrl, dt, RADIUS, model.torque_form(RADIUS), record_after_release=0.005))
    step = rec.t[1] - rec.t[0]
    i0, i1 = int(round(rec.motion_start / step)), int(round(rec.release_time / step))
    w = rec.theta_dot[i0:i1]
    q = model.quantities(RADIUS, rec.theta[i0:i1], w, np.gradient(w, step))
    t_rel = rec.t[i0:i1] - rec.t[i0]
    t_model = float(t_rel[np.argmax(q["M_A"] > 0)]) if q["M_A"].max() > 0 else float("nan")
    g = body.resting
    N, moment = rec.force_plate[i0:i1], rec.moment_plate[i0:i1]
    share_B = (g.l_A - moment / np.maximum(N, 1e-12)) / (g.l_A + g.l_B)
    lost = rec.grasp.time if np.isfinite(rec.grasp.time) else float(t_rel[-1])
    # the plant rocks on its contacts (a ~8 ms mode the motion's start excites): B's load is gone for good
    # only after its last return
    loaded = np.flatnonzero((share_B >= B_UNLOADED) & (t_rel < min(t_model + 0.02, lost)))
    t_plant = float(t_rel[min(loaded[-1] + 1, len(t_rel) - 1)]) if loaded.size else 0.0
    return Onset(t_model, t_plant, rec.grasp.state, float(rec.grasp.time), float(q["M_A"][0]), float(q["M_B"].min()))

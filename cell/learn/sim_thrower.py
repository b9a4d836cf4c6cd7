"""The learner's thrower on the simulated plant: plan → command → PyBullet → camera.

This is where planner and plant meet (``cell.sim`` never imports ``cell.plan``):
the plan's B-spline and release become a :class:`~cell.sim.ThrowCommand`
whose feed-forward torque is the *nominal* model's inverse dynamics (eq 20),
the plant throws, and its camera measures the flight at the planned flight
time. Ground truth rides along in the observation for evaluation only.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from cell.model import ThrowModel
from cell.plan import PlanResult
from cell.sim.plant import Plant
from cell.sim.throw import ThrowCommand

from .virtual_goal import Observation

RECORD_MARGIN_S = 0.005  # simulate a little past the last instant anyone looks at


def command_from_plan(plan: PlanResult, model: ThrowModel, record_after_release: float) -> ThrowCommand:
    """The robot's command for a feasible plan: its trajectory, radius and nominal feed-forward."""
    if not plan.feasible or plan.trajectory is None or plan.release is None:
        raise ValueError(f"cannot execute an infeasible plan ({plan.reason})")
    radius = plan.release.radius
    return ThrowCommand(
        ctrl=np.asarray(plan.trajectory.ctrl, float),
        knot_dt=float(plan.trajectory.dt),
        radius=float(radius),
        feedforward=model.torque_form(radius),
        record_after_release=float(record_after_release),
    )


class SimThrower:
    """Throws plans on a :class:`~cell.sim.plant.Plant` and measures them with its camera.

    Parameters
    ----------
    plant : the simulated cell.
    model : the nominal model (for the feed-forward torque only).
    seed : seeds the camera's noise and frame drops; trial j uses the stream (seed, j).
    """

    def __init__(self, plant: Plant, model: ThrowModel, seed: int = 0):
        self.plant = plant
        self.model = model
        self.seed = int(seed)
        self.records = []  # the ground truth of every throw, in order

    def __call__(self, plan: PlanResult, trial: int) -> Observation:
        t_f = plan.release.flight_time
        window_end = self.plant.spec.camera.window_end or 0.0
        command = command_from_plan(plan, self.model, max(t_f, window_end) + RECORD_MARGIN_S)
        record = self.plant.throw(command)
        self.records.append(record)
        rng = np.random.default_rng([self.seed, trial])
        frames, fit = self.plant.measure(record, t_f, rng)
        true = record.goal_state(t_f)
        measured = fit.z.copy()
        if fit.ok:  # the camera's φ is known modulo 2π: report it next to the plan's goal
            measured[2] += 2 * np.pi * np.round((plan.goal[2] - measured[2]) / (2 * np.pi))
        true[2] += 2 * np.pi * np.round((plan.goal[2] - true[2]) / (2 * np.pi))
        i = record.release_index
        sep = record.separation
        details = {
            "grasp_detail": record.grasp.detail,
            "release_tracking": {
                "theta_error": float(record.theta[i] - plan.release.theta),
                "theta_dot_error": float(record.theta_dot[i] - plan.release.theta_dot),
            },
            "separation": {
                "time_after_release_s": _num(sep.time_after_release),
                "spin_change_rad_s": _num(sep.spin_change),
                "stopper_contact_end_s": _num(sep.stopper_end),
            },
            "camera": {
                "frames": fit.n_frames,
                "dropped": frames.dropped,
                "residual_m": _num(fit.residual_rms),
                "gravity_fit_mps2": _num(fit.gravity),
            },
            "sim_wall_time_s": record.wall_time_s,
        }
        return Observation(
            ok=fit.ok,
            measured=measured,
            measured_std=fit.z_std,
            true=true,
            grasp=record.grasp.state,
            reason=fit.reason,
            details=MappingProxyType(details),
        )


def _num(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)

"""The learner's thrower on the simulated plant: plan → command → PyBullet → camera.

This is where planner and plant meet (``cell.sim`` never imports ``cell.plan``,
nor ``cell.learn`` the simulator: the adapter lives in ``cell.run``):
the plan's B-spline and release become a :class:`~cell.sim.ThrowCommand`
whose feed-forward torque is the *nominal* model's inverse dynamics (eq 20),
the plant throws, and its camera measures the flight at the planned flight
time. Ground truth rides along in the observation for evaluation only.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from cell.json_numbers import finite_or_none as _num
from cell.learn.issues import CAMERA_OUTLIERS, FLIGHT_DISTURBED, FRAMES_DROPPED, GRASP_LOST, MISLOADED, Issue
from cell.learn.virtual_goal import Observation
from cell.model import ThrowModel
from cell.plan import PlanResult
from cell.sim.camera import BallisticFit, Frames
from cell.sim.plant import Plant
from cell.sim.record import TrialRecord
from cell.sim.throw import ThrowCommand

RECORD_MARGIN_S = 0.005  # simulate a little past the last instant anyone looks at
# Frames lost beyond this share of the window are reported (the default camera loses 5 %).
DROPPED_SHARE_REPORTED = 0.2
# Outliers beyond this share of the markers are reported: a marker or two at the edge of a contact
# is no camera fault (the counts are in every trial's camera summary and on /camera/fit regardless).
OUTLIER_SHARE_REPORTED = 0.005
# Frames that stop fitting a free flight this close to the planned flight time are the part arriving: its
# goal lies inside the nest (or on its mate), so it touches the target a few ms before it gets there.
ARRIVAL_S = 0.02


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


@dataclass(frozen=True, eq=False)
class Thrown:
    """One throw of a plan: the command sent, the plant's ground truth, and what the camera made of it.

    ``loads``: the loadings from the conveyor before it (the last put the part on the arm; those before were
    misloaded and taken away); empty when the part was put on the arm directly.
    """

    command: ThrowCommand
    record: TrialRecord
    frames: Frames
    fit: BallisticFit
    loads: tuple = ()


@dataclass(frozen=True, eq=False)
class Misloaded:
    """A trial that was never thrown: every part loaded for it settled out of pose."""

    loads: tuple


class SimThrower:
    """Throws plans on a :class:`~cell.sim.plant.Plant` and measures them with its camera.

    Parameters
    ----------
    plant : the simulated cell.
    model : the nominal model (for the feed-forward torque only).
    seed : seeds the camera's noise and frame drops; trial j uses the stream (seed, j).
    cycles : a :class:`cell.run.cycle.CycleRunner`: every trial is a cycle of the production cell (loaded from
        the belt, carried to its start, thrown, the arm back at the load pose); None: the part is put on the arm
        at the throw's start angle.
    """

    def __init__(self, plant: Plant, model: ThrowModel, seed: int = 0, cycles=None):
        self.plant = plant
        self.model = model
        self.seed = int(seed)
        self.cycles = cycles
        self.thrown: list[Thrown | Misloaded] = []  # every throw (or trial never thrown), in order, as measured

    def __call__(self, plan: PlanResult, trial: int) -> Observation:
        t_f = plan.release.flight_time
        window_end = self.plant.spec.camera.window_end or 0.0
        command = command_from_plan(plan, self.model, max(t_f, window_end) + RECORD_MARGIN_S)
        loads: tuple = ()
        if self.cycles is None:
            record = self.plant.throw(command)
        else:
            loads = self._load(command.radius, trial)
            if loads[-1].misloaded:
                self.thrown.append(Misloaded(loads))
                why = f"misloaded {len(loads)}×: {loads[-1].detail}"
                return Observation(ok=False, measured=np.full(4, np.nan), measured_std=np.full(4, np.nan), true=None,
                                   grasp="held", reason=why, issues=(Issue(MISLOADED, why),))
            record = self.cycles.run(plan, command, loads[-1])
        rng = np.random.default_rng([self.seed, trial])
        frames, fit = self.plant.measure(record, t_f, rng)
        self.thrown.append(Thrown(command, record, frames, fit, loads))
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
            "camera": camera_summary(frames, fit),
        }
        issues = trial_issues(record, frames, fit)
        if len(loads) > 1:
            issues += (Issue(MISLOADED, f"{len(loads) - 1} part(s) misloaded before this one: {loads[0].detail}"),)
        details["issues"] = [i.to_dict() for i in issues]
        return Observation(
            ok=fit.ok,
            measured=measured,
            measured_std=fit.z_std,
            true=true,
            grasp=record.grasp.state,
            reason=fit.reason,
            details=MappingProxyType(details),
            issues=issues,
        )


    def _load(self, radius: float, trial: int) -> tuple:
        """Parts from the belt onto the arm until one settles in pose (or ``MISLOAD_RETRIES`` were misloaded)."""
        from .cycle import MISLOAD_RETRIES

        loads = []
        for attempt in range(MISLOAD_RETRIES):
            loads.append(self.cycles.load(radius, (trial, attempt)))
            if not loads[-1].misloaded:
                break
        return tuple(loads)


def camera_summary(frames, fit) -> dict:
    """What the camera saw of one throw and how the fit took it (JSON-ready)."""
    return {
        "frames": fit.n_frames,
        "dropped": frames.dropped,
        "markers": fit.markers,
        "outliers": fit.outliers,
        "disturbed_frames": fit.disturbed_frames,
        "noise_m": _num(fit.noise),
        "residual_m": _num(fit.residual_rms),
        "gravity_fit_mps2": _num(fit.gravity),
    }


def trial_issues(record, frames, fit) -> tuple[Issue, ...]:
    """What went wrong in one throw as the plant and its camera show it: the grasp, lost frames, outliers, contacts."""
    issues = []
    if record.grasp.state != "held":
        issues.append(Issue(GRASP_LOST, f"{record.grasp.state}: {record.grasp.detail}"))
    window = frames.t.size + frames.dropped
    if window and frames.dropped > DROPPED_SHARE_REPORTED * window:
        issues.append(Issue(FRAMES_DROPPED, f"{frames.dropped} of {window} frames lost"))
    if fit.outliers > OUTLIER_SHARE_REPORTED * fit.markers:
        issues.append(Issue(CAMERA_OUTLIERS, f"{fit.outliers} of {fit.markers} marker positions rejected as gross errors "
                                             f"by the robust fit"))
    if fit.disturbed_frames and not fit.disturbed_from >= fit.flight_time - ARRIVAL_S:
        issues.append(Issue(FLIGHT_DISTURBED, f"{fit.disturbed_frames} frames from {fit.disturbed_from:.3f} s after release "
                                              f"do not fit a free flight (the part touched something?): left out of the fit"))
    return tuple(issues)

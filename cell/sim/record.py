"""What one trial leaves behind: the ground truth, step by step, and its summaries.

Times are on the plant clock (0 when the part is placed on the held arm)
unless a name says ``after_release``. Plane states are the paper's
(x, y, φ, ẋ, ẏ, φ̇) of the part's CoM and u–v frame, φ unwrapped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

GRASP_STATES = ("held", "slipped", "rolled_A", "rolled_B", "lifted")


@dataclass(frozen=True)
class PartOnArm:
    """Where the part and the stoppers are, in arm coordinates (u along the arm) [m]."""

    radius: float  # the part's CoM along u
    height: float  # the part's CoM above the arm's top surface (d)
    outer_face: float  # u of the outer stopper's face toward the part
    inner_face: float  # u of the inner stopper's face toward the part


@dataclass(frozen=True)
class GraspReport:
    """The dynamic grasp before release.

    Attributes
    ----------
    state : one of :data:`GRASP_STATES`.
    time : s after the motion started when the grasp was lost (NaN when held).
    detail : one line: what was seen (e.g. "tilted 0.41° about A, 91 % of the load on A").
    max_slide, max_lift : m — largest motion of the CoM along and off the arm, relative to
        where it rested when the motion started.
    max_tilt : rad — largest rotation relative to the arm (CCW positive).
    """

    state: str
    time: float
    detail: str
    max_slide: float
    max_lift: float
    max_tilt: float


@dataclass(frozen=True)
class SeparationReport:
    """How the part really left the arm after the commanded release.

    Attributes
    ----------
    time_after_release : s — end of the last contact of the first contact interval after
        the release (NaN if the part never left).
    plate_end, stopper_end : s after release — end of the last contact with the thin plate / a
        stopper in that interval (0: none after the release).
    spin_change : rad/s — the part's spin at separation minus the arm's speed at release
        (the nominal model assumes 0).
    recontact_after_release : s — a later contact with the arm (NaN: none).
    """

    time_after_release: float
    plate_end: float
    stopper_end: float
    spin_change: float
    recontact_after_release: float


@dataclass(frozen=True, eq=False)
class TrialRecord:
    """Ground truth of one throw, sampled at every plant step (n steps).

    Attributes
    ----------
    t : (n,) s — plant clock at the start of each step.
    motion_start, release_time : s — when the reference motion starts and when the arm
        is commanded to brake (the release instant t_t of the plan).
    theta, theta_dot : (n,) rad, rad/s — the joint.
    theta_ref : (n,) rad — the reference (NaN after release, but for a cycle's return).
    theta_dot_ref : (n,) rad/s — its speed, likewise.
    tau : (n,) N m — motor torque applied (after clipping to the torque–speed curve).
    tau_friction : (n,) N m — the joint's friction torque (opposes motion).
    position_W : (n, 3) m, R_WP : (n, 3, 3) — the part in the world.
    state : (n, 6) — the part's plane state (x, y, φ unwrapped, ẋ, ẏ, φ̇), SI.
    force_plate, force_outer, force_inner, force_arm : (n,) N — total normal force on the
        part from each link of the arm.
    placement : where the part and stoppers were.
    grasp, separation : the summaries.
    out_of_plane : m — largest |world y| of the CoM; tilt : rad — largest out-of-plane tilt.
    wall_time_s : s — how long the simulation took.
    moment_plate : (n,) N m — moment of the thin plate's normal forces about the part's CoM, along
        the arm (the centre of pressure is moment / force_plate).
    phases : the cycle's phases as (name, start, end) on the plant clock: ``settle`` (a trial's rest before the
        motion) or ``carry`` and ``dwell`` (a cycle's), then ``throw``, ``brake`` and a cycle's ``return``.
    reference : the return's planned motion (a :class:`~cell.sim.throw.JointMotion`), or None.
    """

    t: np.ndarray
    motion_start: float
    release_time: float
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ref: np.ndarray
    tau: np.ndarray
    tau_friction: np.ndarray
    position_W: np.ndarray = field(repr=False)
    R_WP: np.ndarray = field(repr=False)
    state: np.ndarray = field(repr=False)
    force_plate: np.ndarray = field(repr=False)
    force_outer: np.ndarray = field(repr=False)
    force_inner: np.ndarray = field(repr=False)
    force_arm: np.ndarray = field(repr=False)
    placement: PartOnArm
    grasp: GraspReport
    separation: SeparationReport
    out_of_plane: float
    tilt: float
    wall_time_s: float
    moment_plate: np.ndarray | None = field(default=None, repr=False)  # (n,) N m: Σ F_i u_i of the plate's forces about the CoM
    theta_dot_ref: np.ndarray | None = field(default=None, repr=False)  # (n,) rad/s, NaN where there is no reference
    phases: tuple[tuple[str, float, float], ...] = ()  # (name, start, end) on the plant clock: settle | carry, dwell; throw, brake[, return]
    reference: object = field(default=None, repr=False)  # the return's JointMotion, for the log (None: no return)

    @property
    def time_step(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def release_index(self) -> int:
        """Index of the step at which braking starts."""
        return int(np.argmin(np.abs(self.t - self.release_time)))

    def state_after_release(self, t_after_release) -> np.ndarray:
        """(m, 6) plane states at times after the commanded release, linearly interpolated.

        Between two 0.5 ms steps of a free flight the interpolation error is
        g Δt²/8 ≈ 0.3 µm in position.
        """
        t_query = self.release_time + np.atleast_1d(np.asarray(t_after_release, float))
        if np.any(t_query > self.t[-1] + 1e-12) or np.any(t_query < self.t[0]):
            raise ValueError(f"time outside the record ({self.t[0]:.4f} … {self.t[-1]:.4f} s on the plant clock)")
        return np.stack([np.interp(t_query, self.t, self.state[:, k]) for k in range(6)], axis=-1)

    def goal_state(self, flight_time: float) -> np.ndarray:
        """(4,) the true z = (x, y, φ, ẏ) ``flight_time`` [s] after the commanded release."""
        s = self.state_after_release([flight_time])[0]
        return np.array([s[0], s[1], s[2], s[4]])

"""The flight camera and its least-squares ballistic fit (the paper's Section V-B, step 6).

The camera sees the part's markers in the throwing plane at ``rate_hz``, in a
window of the flight, each coordinate with Gaussian noise, some frames lost.
From each frame the part's planar pose (x, y, φ) follows by a 2-D
Procrustes fit of the known marker layout; over the frames, x is fitted
linear in time, y quadratic and φ linear (ordinary least squares, each
channel's noise estimated from its own residuals). The measured goal state is
the fit evaluated at the planned flight time, with its standard error from
the fit's covariance.

Times are after the commanded release [s]; all lengths in m, angles in rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.model import frames as fr

from .part import marker_positions, markers_uv
from .record import TrialRecord
from .spec import CameraSpec, PartBody

MIN_FRAMES = 5  # a quadratic in y and two unknowns per channel need a few more than 3 frames


@dataclass(frozen=True, eq=False)
class Frames:
    """What the camera recorded.

    Attributes
    ----------
    t : (m,) s after the commanded release.
    points : (m, k, 2) m — the k markers in the throwing plane (noisy).
    layout : (k, 2) m — the markers in the part's u–v frame, relative to its CoM (known to the camera).
    dropped : number of frames lost in the window.
    """

    t: np.ndarray
    points: np.ndarray
    layout: np.ndarray
    dropped: int = 0


@dataclass(frozen=True, eq=False)
class BallisticFit:
    """The fitted flight and the measured goal state.

    Attributes
    ----------
    ok : False when there were too few frames (then ``z`` and ``z_std`` are NaN).
    z : (4,) x [m], y [m], φ [rad], ẏ [m/s] at ``flight_time``.
    z_std : (4,) their standard errors.
    flight_time : s after release at which z is evaluated.
    coef_x : (2,) x = a0 + a1 t;  coef_y : (3,) y = b0 + b1 t + b2 t²;  coef_phi : (2,).
    gravity : m/s² — −2 b2, the fit's own estimate (a check on the camera's scale).
    residual_rms : m — RMS distance between the markers seen and the fitted flight's markers.
    n_frames : frames used.
    reason : why the fit failed ("" when ok).
    """

    ok: bool
    z: np.ndarray
    z_std: np.ndarray
    flight_time: float
    coef_x: np.ndarray
    coef_y: np.ndarray
    coef_phi: np.ndarray
    gravity: float
    residual_rms: float
    n_frames: int
    reason: str = ""

    def pose_at(self, t) -> np.ndarray:
        """(m, 3) fitted (x, y, φ) at times t [s after release]."""
        t = np.atleast_1d(np.asarray(t, float))
        return np.column_stack(
            [np.polyval(self.coef_x[::-1], t), np.polyval(self.coef_y[::-1], t), np.polyval(self.coef_phi[::-1], t)]
        )


def project_markers(position, angle, layout) -> np.ndarray:
    """(m, k, 2) plane positions of markers ``layout`` (k, 2) on a part at ``position`` (m, 2), ``angle`` (m,)."""
    position = np.atleast_2d(np.asarray(position, float))
    angle = np.atleast_1d(np.asarray(angle, float))
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    u, v = layout[None, :, 0], layout[None, :, 1]
    return np.stack([position[:, :1] + c * u - s * v, position[:, 1:] + s * u + c * v], axis=-1)


def observe(record: TrialRecord, part: PartBody, camera: CameraSpec, flight_time: float, rng: np.random.Generator) -> Frames:
    """The camera's frames of one trial (markers from the true 3-D pose, seen along world y).

    Frames fall on the plant clock every 1/rate_hz from ``window_start`` to
    ``window_end`` (None: ``flight_time``) after the commanded release.
    """
    dt = record.time_step
    period = max(int(round(1.0 / (camera.rate_hz * dt))), 1)
    t_after = record.t - record.release_time
    end = flight_time if camera.window_end is None else camera.window_end
    steps = np.arange(record.t.size)
    on_clock = (steps % period) == 0
    in_window = (t_after >= camera.window_start - 1e-9) & (t_after <= end + 1e-9)
    idx = np.flatnonzero(on_clock & in_window)
    kept = idx[rng.random(idx.size) >= camera.drop_probability]
    rel_P = marker_positions(part) - part.com  # (k, 3)
    world = record.position_W[kept, None, :] + np.einsum("mij,kj->mki", record.R_WP[kept], rel_P)
    points = fr.world_to_plane(world)
    points = points + rng.normal(0.0, camera.noise, points.shape) if camera.noise > 0 else points
    return Frames(t=t_after[kept], points=points, layout=markers_uv(part), dropped=int(idx.size - kept.size))


def frame_poses(frames: Frames) -> np.ndarray:
    """(m, 3) per-frame planar pose (x, y, φ) by 2-D Procrustes on the marker layout, φ unwrapped."""
    q = frames.layout  # (k, 2)
    q_bar = q.mean(axis=0)
    p_bar = frames.points.mean(axis=1)  # (m, 2)
    qc = q - q_bar
    pc = frames.points - p_bar[:, None, :]
    # maximise Σ pᵢ · R(φ) qᵢ: tan φ = Σ (q × p) / Σ (q · p)
    cross = np.einsum("k,mk->m", qc[:, 0], pc[:, :, 1]) - np.einsum("k,mk->m", qc[:, 1], pc[:, :, 0])
    dot = np.einsum("kj,mkj->m", qc, pc)
    phi = np.unwrap(np.arctan2(cross, dot))
    c, s = np.cos(phi), np.sin(phi)
    com = p_bar - np.stack([c * q_bar[0] - s * q_bar[1], s * q_bar[0] + c * q_bar[1]], axis=-1)
    return np.column_stack([com, phi])


def _ols(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least squares b ≈ A c: coefficients and their covariance (noise from the residuals)."""
    coef, *_ = np.linalg.lstsq(A, b, rcond=None)
    dof = max(A.shape[0] - A.shape[1], 1)
    s2 = float(np.sum((b - A @ coef) ** 2)) / dof
    return coef, s2 * np.linalg.inv(A.T @ A)


def fit_ballistic(frames: Frames, flight_time: float) -> BallisticFit:
    """Fit x linear, y quadratic, φ linear in time and evaluate z at ``flight_time`` [s after release]."""
    m = frames.t.size
    nan4 = np.full(4, np.nan)
    if m < MIN_FRAMES:
        reason = f"only {m} camera frames in the window (need {MIN_FRAMES})"
        return BallisticFit(False, nan4, nan4, flight_time, np.full(2, np.nan), np.full(3, np.nan),
                            np.full(2, np.nan), float("nan"), float("nan"), m, reason)
    pose = frame_poses(frames)
    t = frames.t
    # centre time on the window for conditioning; convert back afterwards
    t0 = float(t.mean())
    tau = t - t0
    A1 = np.column_stack([np.ones(m), tau])
    A2 = np.column_stack([np.ones(m), tau, tau**2])
    cx, Cx = _ols(A1, pose[:, 0])
    cy, Cy = _ols(A2, pose[:, 1])
    cp, Cp = _ols(A1, pose[:, 2])
    T = flight_time - t0
    e1, e2, d2 = np.array([1.0, T]), np.array([1.0, T, T * T]), np.array([0.0, 1.0, 2.0 * T])
    z = np.array([e1 @ cx, e2 @ cy, e1 @ cp, d2 @ cy])
    z_std = np.sqrt([e1 @ Cx @ e1, e2 @ Cy @ e2, e1 @ Cp @ e1, d2 @ Cy @ d2])
    # the same polynomials about t = 0
    coef_x = np.array([cx[0] - cx[1] * t0, cx[1]])
    coef_y = np.array([cy[0] - cy[1] * t0 + cy[2] * t0 * t0, cy[1] - 2 * cy[2] * t0, cy[2]])
    coef_phi = np.array([cp[0] - cp[1] * t0, cp[1]])
    fit = BallisticFit(True, z, z_std, flight_time, coef_x, coef_y, coef_phi, float(-2.0 * cy[2]), 0.0, m)
    fitted = fit.pose_at(t)
    predicted = project_markers(fitted[:, :2], fitted[:, 2], frames.layout)
    rms = float(np.sqrt(np.mean(np.sum((predicted - frames.points) ** 2, axis=-1))))
    return BallisticFit(True, z, z_std, flight_time, coef_x, coef_y, coef_phi, fit.gravity, rms, m)

"""The flight camera and its robust ballistic fit (the paper's Section V-B, step 6).

The camera sees the part's markers in the throwing plane at ``rate_hz``, in a
window of the flight, each coordinate with Gaussian noise, some frames lost
and, if the plant says so, some markers gross errors (a reflection, one
marker taken for another). The flight is x linear in time, y quadratic and φ
linear, fitted to the markers themselves — every marker seen measures the
rigid layout at the flight's pose:

1. a start: each frame's pose by 2-D Procrustes on the known marker layout —
   on the markers whose distances to the others match the layout
   (:func:`rigid_markers`), since one gross error can turn a frame's pose any
   way at all — and each channel by ordinary least squares;
2. a Huber M-estimate over every marker coordinate (iteratively reweighted
   least squares), its scale from the median absolute residual, so that a
   gross error pulls with a bounded force instead of its square;
3. markers further than ``REJECT_SIGMA`` robust σ from that fit are rejected;
   Gauss–Newton least squares on the rest gives the flight and its covariance
   (noise from the inliers' residuals). With none rejected this is ordinary
   least squares on every marker, and ``robust=False`` skips 2–3 for comparison.

Rejected markers are of two kinds. Scattered ones are *outliers* of the
camera. Whole frames in a row (``DISTURBED_RUN`` or more, every marker) are
the flight itself leaving the model — a part that touches its target or a
pallet before the planned flight time, as a first trial that misses does —
and are counted as *disturbed* frames instead.

The measured goal state is the fit evaluated at the planned flight time, with
its standard error from the fit's covariance.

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
HUBER_K = 1.345  # Huber's threshold in robust σ: 95 % efficient on Gaussian noise
# A marker this many robust σ from the fit is an outlier: for 2-D Gaussian noise a false
# rejection has probability exp(−5²/2) ≈ 4e-6 per marker, under 1 % per flight of ~1000 markers.
REJECT_SIGMA = 5.0
NOISE_FLOOR = 1e-9  # m: the robust σ of noise-free frames (round-off) is taken as this, not 0
MAD_TO_SIGMA = 1.4826  # σ of a Gaussian over its median absolute deviation
N_PARAMS = 7  # x: a0 a1, y: b0 b1 b2, φ: c0 c1 (in time about the window's mean)
# Frames in a row with every marker rejected that count as a disturbed flight, not as outliers: with
# 10 % outliers all four markers of a frame are gross errors in 1e-4 of the frames, three in a row never.
DISTURBED_RUN = 3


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

    @property
    def markers(self) -> int:
        """Marker positions seen (frames × markers)."""
        return int(self.points.shape[0] * self.points.shape[1])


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
    residual_rms : m — RMS distance between the inlier markers and the fitted flight's markers.
    n_frames : frames used.
    reason : why the fit failed ("" when ok).
    outliers : marker positions rejected as gross errors of the camera (0 for ``robust=False``).
    markers : marker positions seen (inliers + rejected).
    disturbed_frames : frames rejected whole, in runs, where the flight was not free (e.g. a contact).
    disturbed_from : s after release of the first of them (NaN: none).
    noise : m — the marker noise σ per coordinate, from the inliers' residuals (NaN when not ok).
    rejected : (m, k) bool — which markers of which frame were rejected (None when not ok).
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
    outliers: int = 0
    markers: int = 0
    noise: float = float("nan")
    rejected: np.ndarray | None = None
    disturbed_frames: int = 0
    disturbed_from: float = float("nan")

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
    if camera.outlier_probability > 0:  # drawn after the noise: without outliers the stream is as it always was
        points = with_outliers(points, camera.outlier_probability, camera.outlier, rng)
    return Frames(t=t_after[kept], points=points, layout=markers_uv(part), dropped=int(idx.size - kept.size))


def with_outliers(points: np.ndarray, probability: float, distance: float, rng: np.random.Generator) -> np.ndarray:
    """``points`` (m, k, 2) with each marker, with ``probability``, moved ``distance`` [m] in a random direction."""
    hit = rng.random(points.shape[:2]) < probability
    angle = rng.uniform(0.0, 2 * np.pi, points.shape[:2])
    shift = distance * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    return points + np.where(hit[..., None], shift, 0.0)


def frame_poses(frames: Frames, weights: np.ndarray | None = None) -> np.ndarray:
    """(m, 3) per-frame planar pose (x, y, φ) by 2-D Procrustes on the marker layout, φ unwrapped.

    ``weights`` (m, k), if given, weigh each frame's markers (0 leaves a marker out; each frame needs
    two markers of nonzero weight).
    """
    q = frames.layout  # (k, 2)
    w = np.ones(frames.points.shape[:2]) if weights is None else np.asarray(weights, float)
    w = w / w.sum(axis=1, keepdims=True)
    q_bar = w @ q  # (m, 2): the weighted centroid of the layout, per frame
    p_bar = np.einsum("mk,mkj->mj", w, frames.points)
    qc = q[None, :, :] - q_bar[:, None, :]
    pc = frames.points - p_bar[:, None, :]
    # maximise Σ wᵢ pᵢ · R(φ) qᵢ: tan φ = Σ w (q × p) / Σ w (q · p)
    cross = np.einsum("mk,mk->m", w, qc[..., 0] * pc[..., 1] - qc[..., 1] * pc[..., 0])
    dot = np.einsum("mk,mkj->m", w, qc * pc)
    phi = np.unwrap(np.arctan2(cross, dot))
    c, s = np.cos(phi), np.sin(phi)
    com = p_bar - np.stack([c * q_bar[:, 0] - s * q_bar[:, 1], s * q_bar[:, 0] + c * q_bar[:, 1]], axis=-1)
    return np.column_stack([com, phi])


def rigid_markers(frames: Frames) -> np.ndarray:
    """(m, k) bool: the markers of each frame whose distances to at least half of the others match the layout.

    A marker seen far from where it is (a gross error) breaks its distances to every other marker of
    its frame; a good one breaks only its distance to that one. Matched means within ``REJECT_SIGMA``
    robust σ of the layout's distance, σ from the median mismatch over all frames (most pairs are good).
    """
    pts, q = frames.points, frames.layout
    k = q.shape[0]
    seen = np.linalg.norm(pts[:, :, None, :] - pts[:, None, :, :], axis=-1)  # (m, k, k)
    layout = np.linalg.norm(q[:, None, :] - q[None, :, :], axis=-1)
    mismatch = np.abs(seen - layout)
    pairs = mismatch[:, ~np.eye(k, dtype=bool)]
    sigma = max(MAD_TO_SIGMA * float(np.median(pairs)) if pairs.size else 0.0, NOISE_FLOOR)
    matched = (mismatch <= REJECT_SIGMA * sigma) & ~np.eye(k, dtype=bool)
    return matched.sum(axis=2) >= max(k // 2, 1)  # at least half of the k − 1 others


# ---------------------------------------------------------------- the fit, in time τ about the window's mean
def _pose(p: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return p[0] + p[1] * tau, p[2] + p[3] * tau + p[4] * tau**2, p[5] + p[6] * tau


def _residuals(p, tau, layout, points) -> np.ndarray:
    """(m, k, 2) fitted minus seen marker positions."""
    x, y, phi = _pose(p, tau)
    return project_markers(np.column_stack([x, y]), phi, layout) - points


def _jacobian(p, tau, layout) -> np.ndarray:
    """(m, k, 2, 7) derivatives of the fitted marker positions by the parameters."""
    phi = p[5] + p[6] * tau
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    u, v = layout[None, :, 0], layout[None, :, 1]
    d_phi = np.stack([-s * u - c * v, c * u - s * v], axis=-1)  # (m, k, 2)
    m, k = d_phi.shape[:2]
    J = np.zeros((m, k, 2, N_PARAMS))
    T = np.broadcast_to(tau[:, None], (m, k))
    J[..., 0, 0], J[..., 0, 1] = 1.0, T
    J[..., 1, 2], J[..., 1, 3], J[..., 1, 4] = 1.0, T, T**2
    J[..., 5], J[..., 6] = d_phi, d_phi * T[..., None]
    return J


def _start(pose: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Ordinary least squares of each channel of the per-frame poses."""
    A = np.column_stack([np.ones_like(tau), tau, tau**2])
    cx = np.linalg.lstsq(A[:, :2], pose[:, 0], rcond=None)[0]
    cy = np.linalg.lstsq(A, pose[:, 1], rcond=None)[0]
    cp = np.linalg.lstsq(A[:, :2], pose[:, 2], rcond=None)[0]
    return np.concatenate([cx, cy, cp])


def _robust_sigma(r: np.ndarray) -> float:
    return max(MAD_TO_SIGMA * float(np.median(np.abs(r))), NOISE_FLOOR)


# The normal equations are formed with einsum: a 7-column least squares over ~2000 rows is
# microseconds of work that multithreaded BLAS (lstsq, SVD, even J.T @ J) turns into tens
# of milliseconds on a busy machine.
def _weighted_step(p, tau, layout, points, weights) -> tuple[np.ndarray, np.ndarray]:
    """One Gauss–Newton step of Σ w r² (weights (m, k, 2), 0 drops a coordinate) and the normal matrix."""
    r = _residuals(p, tau, layout, points).reshape(-1)
    J = _jacobian(p, tau, layout).reshape(-1, N_PARAMS)
    WJ = J * weights.reshape(-1, 1)
    N = np.einsum("ni,nj->ij", WJ, J)
    return -np.linalg.solve(N, np.einsum("ni,n->i", WJ, r)), N


def _converged(dp, p, rtol: float = 1e-12) -> bool:
    return bool(np.all(np.abs(dp) <= rtol * (1.0 + np.abs(p))))


def _huber(p, tau, layout, points, iterations: int = 30) -> tuple[np.ndarray, float]:
    """The Huber M-estimate from ``p`` by iteratively reweighted least squares, and the robust σ of its residuals.

    Huber's loss is quadratic within ``HUBER_K`` robust σ of the fit and linear beyond: a coordinate
    there gets weight HUBER_K σ / |r|, so a gross error pulls with a bounded force instead of its square.
    The scale is the start's (a median, which the outliers barely move).
    """
    c = HUBER_K * _robust_sigma(_residuals(p, tau, layout, points))
    for _ in range(iterations):
        r = np.abs(_residuals(p, tau, layout, points))
        dp, _ = _weighted_step(p, tau, layout, points, np.minimum(1.0, c / np.maximum(r, 1e-300)))
        p = p + dp
        if _converged(dp, p, 1e-8):  # only where to reject from: the final least squares polishes
            break
    return p, _robust_sigma(_residuals(p, tau, layout, points))


def _least_squares(p, tau, layout, points, keep, iterations: int = 8) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss–Newton least squares over the markers ``keep`` (m, k): parameters, inlier residuals (n, 2), normal matrix."""
    weights = np.broadcast_to(keep[..., None], points.shape).astype(float)
    for _ in range(iterations):
        dp, N = _weighted_step(p, tau, layout, points, weights)
        p = p + dp
        if _converged(dp, p):
            break
    _, N = _weighted_step(p, tau, layout, points, weights)
    return p, _residuals(p, tau, layout, points)[keep], N


def _failed(frames: Frames, flight_time: float, reason: str) -> BallisticFit:
    nan4 = np.full(4, np.nan)
    return BallisticFit(False, nan4, nan4, flight_time, np.full(2, np.nan), np.full(3, np.nan), np.full(2, np.nan),
                        float("nan"), float("nan"), int(frames.t.size), reason, markers=frames.markers)


def _inliers(frames: Frames, tau: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """Steps 1–2 of the robust fit: the Huber estimate and which markers it accepts, or why there are too few."""
    layout, points = frames.layout, frames.points
    # start from each frame's rigid markers only: a gross error can turn a frame's pose any way at all
    rigid = rigid_markers(frames)
    usable = rigid.sum(axis=1) >= 2
    if np.count_nonzero(usable) < MIN_FRAMES:
        return None, None, (f"only {np.count_nonzero(usable)} camera frames with two markers where the layout puts "
                            f"them (need {MIN_FRAMES})")
    sub = Frames(frames.t[usable], points[usable], layout)
    p = _start(frame_poses(sub, rigid[usable]), tau[usable])
    p, sigma = _huber(p, tau, layout, points)
    keep = np.linalg.norm(_residuals(p, tau, layout, points), axis=-1) <= REJECT_SIGMA * sigma
    frames_kept = np.count_nonzero(keep.any(axis=1))
    if frames_kept < MIN_FRAMES:
        return None, None, f"only {frames_kept} camera frames with markers the fit accepts (need {MIN_FRAMES})"
    return p, keep, ""


def fit_ballistic(frames: Frames, flight_time: float, robust: bool = True) -> BallisticFit:
    """Fit x linear, y quadratic, φ linear in time to the markers and evaluate z at ``flight_time`` [s after release].

    ``robust`` (default): Huber, then outliers rejected; False: ordinary least squares on every marker.
    """
    m = frames.t.size
    if m < MIN_FRAMES:
        return _failed(frames, flight_time, f"only {m} camera frames in the window (need {MIN_FRAMES})")
    t0 = float(frames.t.mean())  # centre time on the window for conditioning; convert back afterwards
    tau = frames.t - t0
    layout, points = frames.layout, frames.points
    if robust:
        p, keep, reason = _inliers(frames, tau)
        if p is None:
            return _failed(frames, flight_time, reason)
    else:
        p, keep = _start(frame_poses(frames), tau), np.ones(points.shape[:2], bool)
    p, r, N = _least_squares(p, tau, layout, points, keep)
    s2 = float(np.sum(r * r)) / max(r.size - N_PARAMS, 1)
    C = s2 * np.linalg.inv(N)
    T = flight_time - t0
    E = np.zeros((4, N_PARAMS))  # z = E p: x, y, φ, ẏ at T
    E[0, :2] = 1.0, T
    E[1, 2:5] = 1.0, T, T * T
    E[2, 5:] = 1.0, T
    E[3, 3:5] = 1.0, 2.0 * T
    z = E @ p
    z_std = np.sqrt(np.diag(E @ C @ E.T))
    cx, cy, cp = p[:2], p[2:5], p[5:]
    # the same polynomials about t = 0
    coef_x = np.array([cx[0] - cx[1] * t0, cx[1]])
    coef_y = np.array([cy[0] - cy[1] * t0 + cy[2] * t0 * t0, cy[1] - 2 * cy[2] * t0, cy[2]])
    coef_phi = np.array([cp[0] - cp[1] * t0, cp[1]])
    rms = float(np.sqrt(np.mean(np.sum(r**2, axis=-1))))
    disturbed = disturbed_frames(~keep)
    return BallisticFit(True, z, z_std, flight_time, coef_x, coef_y, coef_phi, float(-2.0 * cy[2]), rms, m,
                        outliers=int(np.count_nonzero(~keep[~disturbed])), markers=frames.markers,
                        noise=float(np.sqrt(s2)), rejected=~keep, disturbed_frames=int(np.count_nonzero(disturbed)),
                        disturbed_from=float(frames.t[disturbed][0]) if disturbed.any() else float("nan"))


def disturbed_frames(rejected: np.ndarray) -> np.ndarray:
    """(m,) bool: the stretches of frames with rejected markers that hold ``DISTURBED_RUN`` whole frames in a row.

    A flight that stops being free departs from the fit with the time since: its first frames lose
    only some markers, then every one; the stretch is all of them.
    """
    whole = rejected.all(axis=1)
    some = rejected.any(axis=1)
    out = np.zeros_like(whole)
    start = None
    for i, hit in enumerate(np.append(some, False)):
        if hit and start is None:
            start = i
        elif not hit and start is not None:
            if _longest_run(whole[start:i]) >= DISTURBED_RUN:
                out[start:i] = True
            start = None
    return out


def _longest_run(flags: np.ndarray) -> int:
    best = run = 0
    for f in flags:
        run = run + 1 if f else 0
        best = max(best, run)
    return best

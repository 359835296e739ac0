"""Initialization: static start (gravity + gyro bias from still IMU) or moving start (visual-inertial alignment).

The moving start: up-to-scale structure from the first frames (`backend.init_structure`: incremental structure
from motion, then a bundle adjustment that also holds the poses to the gyro's rotations and estimates the gyro
bias), then scale, gravity and velocities by linear least squares (`backend.init_alignment`: VINS-Mono's
alignment, Qin et al., T-RO 2018, Sec. V, with every frame tied to the first), refined on the gravity sphere.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.backend.config import BackendConfig, StillnessConfig
from mdvio.backend.init_alignment import (
    gyro_rotations,
    held_samples,
    preintegrate,
    solve_scale_gravity_velocity,
)
from mdvio.backend.init_structure import MIN_SHARED_TRACKS, bundle_adjust, shared_tracks, up_to_scale_structure
from mdvio.backend.keyframes import median_flow_px
from mdvio.types import FrameObservations, ImuBatch

log = logging.getLogger(__name__)


@dataclass
class InitResult:
    """Initial states of one or more frames (oldest first), in a gravity-aligned world (z up)."""

    mode: str  # "static" or "moving"
    frames: list[FrameObservations]
    T_W_B: list[np.ndarray]
    v_W: list[np.ndarray]
    bias_gyro: np.ndarray
    bias_accel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    scale_rel_sigma: float | None = None  # a moving start's: how well its window pinned the scale


def _yaw(R: np.ndarray) -> float:
    return float(np.arctan2(R[1, 0], R[0, 0]))


def anchored(init: InitResult, T_W_anchor: np.ndarray) -> InitResult:
    """The same start moved so its first pose has the anchor's position and yaw (gravity fixes roll/pitch).

    A re-initialization finds its own gravity-aligned frame; this keeps the output trajectory continuous.
    """
    first = init.T_W_B[0]
    dyaw = _yaw(T_W_anchor[:3, :3]) - _yaw(first[:3, :3])
    c, s = np.cos(dyaw), np.sin(dyaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = T_W_anchor[:3, 3] - T[:3, :3] @ first[:3, 3]
    return InitResult(
        init.mode,
        init.frames,
        [T @ T_W_B for T_W_B in init.T_W_B],
        [T[:3, :3] @ v for v in init.v_W],
        init.bias_gyro,
        init.bias_accel,
    )


def gravity_aligned_rotation(f_B: np.ndarray) -> np.ndarray:
    """`R_W_B` (yaw zero) that maps the mean specific force `f_B` of a still body onto world +z."""
    z_W = np.array([0.0, 0.0, 1.0])
    f = f_B / np.linalg.norm(f_B)
    axis = np.cross(f, z_W)
    angle = np.arctan2(np.linalg.norm(axis), f @ z_W)
    if np.linalg.norm(axis) < 1e-12:
        return np.eye(3) if angle < 1.0 else np.diag([1.0, -1.0, -1.0])
    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_matrix()


def imu_spread_within_noise(imu: ImuBatch, gyro_sigma: float, accel_sigma: float, n_sigmas: float) -> bool:
    """Every gyro and accel axis' std over `imu` below `n_sigmas` times its white noise per sample.

    Image flow alone cannot tell slow motion from track noise; a body that moves at all rotates or
    accelerates, which shows in the gyro/accel spread long before it shows in the flow.
    """
    if len(imu) < 10:
        return False
    gyro_ok = np.all(imu.gyro.std(axis=0) < n_sigmas * gyro_sigma)
    accel_ok = np.all(imu.accel.std(axis=0) < n_sigmas * accel_sigma)
    return bool(gyro_ok and accel_ok)


def is_static(
    imu: ImuBatch,
    first: FrameObservations,
    last: FrameObservations,
    cfg: StillnessConfig,
    focal_px: float,
    noise_sigmas: tuple[float, float],
) -> bool:
    """Still body: low gyro and accel-norm spread, IMU spread within its modelled noise, little image flow.

    `focal_px`: the camera's focal length, px; `noise_sigmas`: the modelled white noise per sample
    `(gyro rad/s, accel m/s^2)`.
    """
    if not imu_spread_within_noise(imu, *noise_sigmas, cfg.zero_velocity_imu_sigmas):
        return False
    flow, shared = median_flow_px(first, last, focal_px)
    gyro_ok = np.max(imu.gyro.std(axis=0)) < cfg.static_gyro_std_max
    accel_ok = np.linalg.norm(imu.accel, axis=1).std() < cfg.static_accel_std_max
    # Tracks that all died within the window mean the image moved a lot; only an image without any tracks
    # leaves the decision to the IMU (which cannot tell rest from constant velocity).
    no_tracks = len(first.track_ids) == 0 or len(last.track_ids) == 0
    flow_ok = no_tracks if shared == 0 else flow < cfg.still_flow_px
    return bool(gyro_ok and accel_ok and flow_ok)


def static_init(imu: ImuBatch, frame: FrameObservations) -> InitResult:
    """Attitude from the mean specific force, gyro bias from the mean rate, zero velocity, origin position."""
    T_W_B = np.eye(4)
    T_W_B[:3, :3] = gravity_aligned_rotation(imu.accel.mean(axis=0))
    return InitResult("static", [frame], [T_W_B], [np.zeros(3)], imu.gyro.mean(axis=0))


def moving_init(
    frames: list[FrameObservations],
    imu: ImuBatch,
    T_B_C: np.ndarray,
    gravity: float,
    cfg: BackendConfig,
    focal_px: float,
    gyro_sigma: float = 0.0,
) -> InitResult | None:
    """Visual-inertial alignment over `frames`; None when the structure or the alignment is not trustworthy.

    `focal_px`: the camera's focal length, px; `gyro_sigma`: the gyro's modelled white noise per sample, rad/s.
    The gyro bias comes from the start's bundle adjustment; a window that leaves it uncertain
    (`cfg.moving_start.init_max_bias_gyro_sigma`) is not used.
    """
    start = cfg.moving_start
    t_ns = [f.t_ns for f in frames]
    held = [held_samples(imu, t_ns[i], t_ns[i + 1]) for i in range(len(frames) - 1)]
    R_B_C = T_B_C[:3, :3]
    gyro = gyro_rotations(held, R_B_C, gyro_sigma)
    R_0_gyro = [np.eye(3)]
    for meas in gyro:
        R_0_gyro.append(R_0_gyro[-1] @ meas.R_b0)
    structure = up_to_scale_structure(frames, start, focal_px, R_0_gyro)
    if structure is None:
        return None
    pixel_sigma = cfg.vision.pixel_sigma_px / focal_px
    adjusted = bundle_adjust(frames, structure[0], pixel_sigma, structure[1], gyro, start.init_bias_gyro_sigma)
    if adjusted is None or adjusted.bias_sigma > start.init_max_bias_gyro_sigma:
        log.info("moving init rejected: gyro bias not observable (sigma %s)", adjusted and adjusted.bias_sigma)
        return None
    T_C0_C, bias_gyro = adjusted.poses, adjusted.bias_gyro
    R_0_B = [T[:3, :3] @ R_B_C.T for T in T_C0_C]
    deltas = [preintegrate(h, bias_gyro) for h in held]
    c = [T[:3, 3] for T in T_C0_C]
    aligned = solve_scale_gravity_velocity(c, R_0_B, deltas, T_B_C[:3, 3], gravity)
    s, g_C0, v_C0 = aligned.scale, aligned.g_C0, aligned.v_C0
    if not np.isfinite(s) or s <= 0 or np.linalg.norm(bias_gyro) > cfg.health.max_bias_gyro:
        log.info("moving init rejected: scale %.3g, gyro bias %s", s, bias_gyro)
        return None
    if not aligned.scale_rel_sigma <= start.init_max_scale_rel_sigma:
        log.info("moving init rejected: scale uncertain (sigma %.3g of it)", aligned.scale_rel_sigma)
        return None
    # World frame: gravity along -z, so world +z is along -g.
    R_W_C0 = gravity_aligned_rotation(-g_C0)
    T_W_B, v_W = [], []
    for T, R_b, v in zip(T_C0_C, R_0_B, v_C0, strict=True):
        T_wb = np.eye(4)
        T_wb[:3, :3] = R_W_C0 @ R_b
        T_wb[:3, 3] = R_W_C0 @ (s * T[:3, 3] - R_b @ T_B_C[:3, 3])
        T_W_B.append(T_wb)
        v_W.append(R_W_C0 @ v)
    log.info("moving init: scale %.3f over %d frames", s, len(frames))
    return InitResult("moving", list(frames), T_W_B, v_W, bias_gyro, scale_rel_sigma=aligned.scale_rel_sigma)


WARN_EVERY_ATTEMPTS = 100  # a moving start still failing after this many tries (5 s at 20 Hz) is said, and again


class Initializer:
    """Buffers the first frames and decides static vs moving start automatically."""

    def __init__(
        self,
        T_B_C: np.ndarray,
        focal_px: float,
        gravity: float,
        cfg: BackendConfig,
        noise_sigmas: tuple[float, float],
    ) -> None:
        """`focal_px`: the camera's focal length, px (calibration)."""
        self.T_B_C, self.gravity, self.cfg = np.asarray(T_B_C, dtype=float), gravity, cfg
        self.focal_px = focal_px
        self.noise_sigmas = noise_sigmas  # modelled IMU white noise per sample (gyro rad/s, accel m/s^2)
        self.frames: list[FrameObservations] = []
        self.attempts = 0

    def add_frame(self, obs: FrameObservations, imu: ImuBatch) -> InitResult | None:
        """Offer one frame; returns the initial states once a start could be established."""
        cfg = self.cfg
        still = cfg.stillness
        self.frames.append(obs)
        span = (obs.t_ns - self.frames[0].t_ns) * 1e-9
        if span >= still.static_window_s - 1e-4:
            window = imu.between(obs.t_ns - int(still.static_window_s * 1e9), obs.t_ns + 1)
            if is_static(window, self.frames[0], obs, still, self.focal_px, self.noise_sigmas):
                return static_init(window, obs)
        if span < cfg.moving_start.init_window_s - 1e-4:
            return None
        self.attempts += 1
        sigma = self.noise_sigmas[0]
        result = moving_init(self._subsample(), imu, self.T_B_C, self.gravity, cfg, self.focal_px, sigma)
        if result is None:
            if self.attempts % WARN_EVERY_ATTEMPTS == 0:
                self._warn_no_start()
            self.frames.pop(0)  # slide the window and retry on the next frame
        return result

    def _warn_no_start(self) -> None:
        """Say why there are no poses yet: settings that can never start would otherwise leave a silent run."""
        shared = max(len(shared_tracks(self.frames[0], f)[0]) for f in self.frames[1:])
        log.warning(
            "no start yet after %d moving-start tries: the first frame of the %.1f s window shares at most %d "
            "tracks with a later one (%d needed, with %.0f px parallax), or the window leaves the gyro bias "
            "uncertain (sigma above %.3g rad/s; rotate more) or the scale (sigma above %.3g of it; accelerate "
            "more); move with more translation and rotation, or tune init_window_s / init_min_parallax_px / "
            "init_max_bias_gyro_sigma / init_max_scale_rel_sigma",
            self.attempts,
            self.cfg.moving_start.init_window_s,
            shared,
            MIN_SHARED_TRACKS,
            self.cfg.moving_start.init_min_parallax_px,
            self.cfg.moving_start.init_max_bias_gyro_sigma,
            self.cfg.moving_start.init_max_scale_rel_sigma,
        )

    def _subsample(self) -> list[FrameObservations]:
        """Frames about one keyframe interval apart (always the first and the last)."""
        picked = [self.frames[0]]
        for f in self.frames[1:-1]:
            if (f.t_ns - picked[-1].t_ns) * 1e-9 >= self.cfg.window.keyframe_interval_s - 1e-4:
                picked.append(f)
        if (self.frames[-1].t_ns - picked[-1].t_ns) * 1e-9 < 0.5 * self.cfg.window.keyframe_interval_s:
            picked.pop()
        picked.append(self.frames[-1])
        return picked

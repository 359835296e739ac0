"""Initialization: static start (gravity + gyro bias from still IMU) or moving start (visual-inertial alignment).

The moving start follows VINS-Mono's linear alignment (Qin et al., T-RO 2018, Sec. V): up-to-scale structure
from the first frames (essential matrix, triangulation, PnP), gyro bias from the rotation mismatch, then one
linear least-squares problem for scale, gravity and per-frame velocities, refined on the gravity sphere.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from backend.config import BackendConfig
from backend.keyframes import median_flow_px
from vio.types import FrameObservations, ImuBatch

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
    imu: ImuBatch, first: FrameObservations, last: FrameObservations, cfg: BackendConfig, noise_sigmas: tuple
) -> bool:
    """Still body: low gyro and accel-norm spread, IMU spread within its modelled noise, little image flow.

    `noise_sigmas` is the modelled white noise per sample `(gyro rad/s, accel m/s^2)`.
    """
    if not imu_spread_within_noise(imu, *noise_sigmas, cfg.zero_velocity_imu_sigmas):
        return False
    flow, shared = median_flow_px(first, last, cfg.focal_px)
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


# ---------------------------------------------------------------- moving start: up-to-scale structure

MIN_SHARED_TRACKS = 15  # tracks the first and last alignment frame must share (essential matrix + triangulation)


def _common(a: FrameObservations, b: FrameObservations) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ids, ia, ib = np.intersect1d(a.track_ids, b.track_ids, return_indices=True)
    return ids, a.xy[ia], b.xy[ib]


def up_to_scale_structure(frames: list[FrameObservations], cfg: BackendConfig) -> list[np.ndarray] | None:
    """Camera poses `T_C0_Ci` (unit-less translation) of every frame, from frame 0, the last frame and PnP.

    Returns None when the first and last frame share too few tracks or too little parallax.
    """
    ids, x0, xl = _common(frames[0], frames[-1])
    if len(ids) < MIN_SHARED_TRACKS:
        return None
    thr = 1.5 / cfg.focal_px
    E, mask = cv2.findEssentialMat(x0, xl, focal=1.0, pp=(0.0, 0.0), method=cv2.RANSAC, prob=0.999, threshold=thr)
    if E is None or E.shape != (3, 3):
        return None
    _, R_l0, t_l0, mask = cv2.recoverPose(E, x0, xl, focal=1.0, pp=(0.0, 0.0), mask=mask)
    inl = mask.ravel() > 0
    # Rotation-compensated parallax: only translation makes structure observable.
    x0h = np.c_[x0, np.ones(len(x0))] @ R_l0.T
    parallax = np.median(np.linalg.norm(x0h[:, :2] / x0h[:, 2:] - xl, axis=1)[inl]) * cfg.focal_px
    if inl.sum() < 12 or parallax < cfg.init_min_parallax_px:
        return None
    P0 = np.hstack([np.eye(3), np.zeros((3, 1))])
    Pl = np.hstack([R_l0, t_l0])
    X = cv2.triangulatePoints(P0, Pl, x0[inl].T, xl[inl].T)
    p_C0 = (X[:3] / X[3]).T
    ok = (p_C0[:, 2] > 0) & ((R_l0 @ p_C0.T + t_l0)[2] > 0)
    points = dict(zip(ids[inl][ok].tolist(), p_C0[ok], strict=True))
    poses = []
    for frame in frames:
        sel = [i for i, tid in enumerate(frame.track_ids.tolist()) if tid in points]
        if len(sel) < 8:
            return None
        obj = np.array([points[int(frame.track_ids[i])] for i in sel])
        ok, rvec, tvec, _ = cv2.solvePnPRansac(
            obj, frame.xy[sel].astype(float), np.eye(3), None, reprojectionError=2.0 * thr, iterationsCount=100
        )
        if not ok:
            return None
        T_Ci_C0 = np.eye(4)
        T_Ci_C0[:3, :3] = cv2.Rodrigues(rvec)[0]
        T_Ci_C0[:3, 3] = tvec.ravel()
        poses.append(np.linalg.inv(T_Ci_C0))
    return poses


# ---------------------------------------------------------------- moving start: IMU side


@dataclass
class _Delta:
    """Preintegrated IMU between two frames at a given gyro bias (bias_accel = 0)."""

    dt: float
    dR: np.ndarray
    dv: np.ndarray
    dp: np.ndarray


def _preintegrate(imu: ImuBatch, t0_ns: int, t1_ns: int, bias_gyro: np.ndarray) -> _Delta:
    """Euler preintegration of rotation, velocity and position over `[t0_ns, t1_ns)` (zero-order hold)."""
    i0 = max(int(np.searchsorted(imu.t_ns, t0_ns, side="right")) - 1, 0)
    i1 = int(np.searchsorted(imu.t_ns, t1_ns, side="left"))
    dR, dv, dp, total = np.eye(3), np.zeros(3), np.zeros(3), 0.0
    for i in range(i0, max(i1, i0 + 1)):
        start = max(int(imu.t_ns[i]), t0_ns)
        end = min(int(imu.t_ns[i + 1]) if i + 1 < len(imu) else t1_ns, t1_ns)
        dt = (end - start) * 1e-9
        if dt <= 0:
            continue
        a = dR @ imu.accel[i]
        dp += dv * dt + 0.5 * a * dt * dt
        dv += a * dt
        dR = dR @ Rotation.from_rotvec((imu.gyro[i] - bias_gyro) * dt).as_matrix()
        total += dt
    return _Delta(total, dR, dv, dp)


def estimate_gyro_bias(R_0_B: list[np.ndarray], imu: ImuBatch, t_ns: list[int]) -> np.ndarray:
    """Gyro bias that makes the preintegrated rotations match the visual body rotations `R_C0_Bi`."""

    def residual(bg: np.ndarray) -> np.ndarray:
        res = []
        for i in range(len(t_ns) - 1):
            d = _preintegrate(imu, t_ns[i], t_ns[i + 1], bg)
            res.append(Rotation.from_matrix(d.dR.T @ R_0_B[i].T @ R_0_B[i + 1]).as_rotvec())
        return np.concatenate(res)

    return least_squares(residual, np.zeros(3), x_scale=0.01).x


def _tangent_basis(g: np.ndarray) -> np.ndarray:
    a = g / np.linalg.norm(g)
    tmp = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    b1 = np.cross(a, tmp)
    b1 /= np.linalg.norm(b1)
    return np.stack([b1, np.cross(a, b1)], axis=1)  # (3, 2)


def solve_scale_gravity_velocity(
    c: list[np.ndarray], R: list[np.ndarray], deltas: list[_Delta], t_B_C: np.ndarray, gravity: float
) -> tuple[float, np.ndarray, np.ndarray]:
    """Linear alignment in the first camera's frame (VINS-Mono eq. 18-19 style).

    Unknowns: per-frame velocity `v_i` (frame C0), gravity `g` (C0), scale `s`. For each pair (i, j):
      s (c_j - c_i) - v_i dt - dt^2/2 g = R_i dp + (R_j - R_i) t_B_C
      v_j - v_i - dt g                  = R_i dv
    with `c_i` the up-to-scale camera centres and `R_i = R_C0_Bi`. Gravity is then refined with |g| fixed.
    Returns `(s, g_C0 (3,), v_C0 (n, 3))`.
    """
    n = len(c)

    def solve(g_fixed: np.ndarray | None, basis: np.ndarray | None) -> np.ndarray:
        ng = 3 if g_fixed is None else 2
        A = np.zeros((6 * (n - 1), 3 * n + ng + 1))
        b = np.zeros(6 * (n - 1))
        for i, d in enumerate(deltas):
            j, r = i + 1, 6 * i
            G = -0.5 * d.dt**2 * np.eye(3)
            A[r : r + 3, 3 * i : 3 * i + 3] = -d.dt * np.eye(3)
            A[r : r + 3, -1] = c[j] - c[i]
            b[r : r + 3] = R[i] @ d.dp + (R[j] - R[i]) @ t_B_C
            A[r + 3 : r + 6, 3 * i : 3 * i + 3] = -np.eye(3)
            A[r + 3 : r + 6, 3 * j : 3 * j + 3] = np.eye(3)
            b[r + 3 : r + 6] = R[i] @ d.dv
            G2 = -d.dt * np.eye(3)
            if g_fixed is None:
                A[r : r + 3, 3 * n : 3 * n + 3] = G
                A[r + 3 : r + 6, 3 * n : 3 * n + 3] = G2
            else:
                A[r : r + 3, 3 * n : 3 * n + 2] = G @ basis
                A[r + 3 : r + 6, 3 * n : 3 * n + 2] = G2 @ basis
                b[r : r + 3] -= G @ g_fixed
                b[r + 3 : r + 6] -= G2 @ g_fixed
        return np.linalg.lstsq(A, b, rcond=None)[0]

    x = solve(None, None)
    g = x[3 * n : 3 * n + 3]
    for _ in range(4):
        g = g / np.linalg.norm(g) * gravity
        basis = _tangent_basis(g)
        x = solve(g, basis)
        g = g + basis @ x[3 * n : 3 * n + 2]
    g = g / np.linalg.norm(g) * gravity
    return float(x[-1]), g, x[: 3 * n].reshape(n, 3)


def moving_init(
    frames: list[FrameObservations], imu: ImuBatch, T_B_C: np.ndarray, gravity: float, cfg: BackendConfig
) -> InitResult | None:
    """Visual-inertial alignment over `frames`; None when the structure or the alignment is not trustworthy."""
    T_C0_C = up_to_scale_structure(frames, cfg)
    if T_C0_C is None:
        return None
    t_ns = [f.t_ns for f in frames]
    R_C_B = T_B_C[:3, :3].T
    R_0_B = [T[:3, :3] @ R_C_B for T in T_C0_C]
    bias_gyro = estimate_gyro_bias(R_0_B, imu, t_ns)
    deltas = [_preintegrate(imu, t_ns[i], t_ns[i + 1], bias_gyro) for i in range(len(frames) - 1)]
    c = [T[:3, 3] for T in T_C0_C]
    s, g_C0, v_C0 = solve_scale_gravity_velocity(c, R_0_B, deltas, T_B_C[:3, 3], gravity)
    if not np.isfinite(s) or s <= 0 or np.linalg.norm(bias_gyro) > cfg.max_bias_gyro:
        log.info("moving init rejected: scale %.3g, gyro bias %s", s, bias_gyro)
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
    return InitResult("moving", list(frames), T_W_B, v_W, bias_gyro)


WARN_EVERY_ATTEMPTS = 100  # a moving start still failing after this many tries (5 s at 20 Hz) is said, and again


class Initializer:
    """Buffers the first frames and decides static vs moving start automatically."""

    def __init__(
        self, T_B_C: np.ndarray, gravity: float, cfg: BackendConfig, noise_sigmas: tuple[float, float]
    ) -> None:
        self.T_B_C, self.gravity, self.cfg = np.asarray(T_B_C, dtype=float), gravity, cfg
        self.noise_sigmas = noise_sigmas  # modelled IMU white noise per sample (gyro rad/s, accel m/s^2)
        self.frames: list[FrameObservations] = []
        self.attempts = 0

    def add_frame(self, obs: FrameObservations, imu: ImuBatch) -> InitResult | None:
        """Offer one frame; returns the initial states once a start could be established."""
        cfg = self.cfg
        self.frames.append(obs)
        span = (obs.t_ns - self.frames[0].t_ns) * 1e-9
        if span >= cfg.static_window_s - 1e-4:
            window = imu.between(obs.t_ns - int(cfg.static_window_s * 1e9), obs.t_ns + 1)
            if is_static(window, self.frames[0], obs, cfg, self.noise_sigmas):
                return static_init(window, obs)
        if span < cfg.init_window_s - 1e-4:
            return None
        self.attempts += 1
        result = moving_init(self._subsample(), imu, self.T_B_C, self.gravity, cfg)
        if result is None:
            if self.attempts % WARN_EVERY_ATTEMPTS == 0:
                self._warn_no_start()
            self.frames.pop(0)  # slide the window and retry on the next frame
        return result

    def _warn_no_start(self) -> None:
        """Say why there are no poses yet: settings that can never start would otherwise leave a silent run."""
        shared = len(_common(self.frames[0], self.frames[-1])[0])
        log.warning(
            "no start yet after %d moving-start tries: the first and last frame of the %.1f s window share %d tracks "
            "(%d needed, and %.0f px parallax); move with more translation, or shorten init_window_s",
            self.attempts,
            self.cfg.init_window_s,
            shared,
            MIN_SHARED_TRACKS,
            self.cfg.init_min_parallax_px,
        )

    def _subsample(self) -> list[FrameObservations]:
        """Frames about one keyframe interval apart (always the first and the last)."""
        picked = [self.frames[0]]
        for f in self.frames[1:-1]:
            if (f.t_ns - picked[-1].t_ns) * 1e-9 >= self.cfg.keyframe_interval_s - 1e-4:
                picked.append(f)
        if (self.frames[-1].t_ns - picked[-1].t_ns) * 1e-9 < 0.5 * self.cfg.keyframe_interval_s:
            picked.pop()
        picked.append(self.frames[-1])
        return picked

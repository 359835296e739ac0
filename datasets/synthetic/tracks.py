"""Simulated feature tracks: static 3-D points projected into a camera that rides a synthetic trajectory.

Each frame yields a `FrameObservations` in undistorted normalised coordinates, with pixel noise, a fraction of
outlier observations (uniform anywhere in the image), finite track lifetimes (a point re-detected later gets a
new track id), optional stretches without any tracks (camera blinded) and, given a second camera, each track's
observation in it (stereo), so the backend can be tested on exactly known geometry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mdvio.calib.euroc_defaults import EUROC_CAM0_INTRINSICS, EUROC_CAM0_RESOLUTION
from mdvio.types import FrameObservations


@dataclass(frozen=True)
class TrackSimConfig:
    """How the simulated frontend behaves."""

    rate_hz: float = 20.0  # camera rate, Hz
    pixel_noise_px: float = 1.0  # Gaussian noise per observation and axis, px
    outlier_fraction: float = 0.0  # share of observations replaced by a random image point
    max_tracks: int = 80  # tracks kept per frame (a frontend's feature budget)
    mean_lifetime_frames: float = 30.0  # tracks end after an exponential lifetime with this mean, frames
    min_depth_m: float = 0.5  # points nearer than this are not tracked, m
    max_depth_m: float = 40.0  # points farther than this are not tracked, m
    intrinsics: tuple[float, float, float, float] = EUROC_CAM0_INTRINSICS  # fx, fy, cx, cy, px
    resolution: tuple[int, int] = EUROC_CAM0_RESOLUTION  # width, height, px
    blackouts_s: tuple[tuple[float, float], ...] = ()  # [start, end) stretches with no tracks, s


def frame_times_ns(duration_s: float, rate_hz: float, t0_ns: int = 0) -> np.ndarray:
    """Camera stamps `t0_ns + round(k * 1e9 / rate_hz)` covering `[0, duration_s]`."""
    n = int(np.floor(duration_s * rate_hz + 1e-9)) + 1
    return t0_ns + np.round(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)


def _visible(points_W: np.ndarray, T_W_C: np.ndarray, cfg: TrackSimConfig) -> tuple[np.ndarray, np.ndarray]:
    """Indices of points inside the image and depth range, and their exact normalised coordinates `(n, 2)`."""
    T_C_W = np.linalg.inv(T_W_C)
    p_C = points_W @ T_C_W[:3, :3].T + T_C_W[:3, 3]
    z = p_C[:, 2]
    ok = (z > cfg.min_depth_m) & (z < cfg.max_depth_m)
    xy = np.full((len(points_W), 2), np.nan)
    xy[ok] = p_C[ok, :2] / z[ok, None]
    fx, fy, cx, cy = cfg.intrinsics
    w, h = cfg.resolution
    u, v = fx * xy[:, 0] + cx, fy * xy[:, 1] + cy
    ok &= (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
    idx = np.flatnonzero(ok)
    return idx, xy[idx]


def simulate_tracks(
    T_W_B: Callable[[float], np.ndarray],
    duration_s: float,
    T_B_C: np.ndarray,
    points_W: np.ndarray,
    seed: int,
    config: TrackSimConfig | None = None,
    t0_ns: int = 0,
    T_B_C1: np.ndarray | None = None,
) -> list[FrameObservations]:
    """Feature tracks of `points_W (M, 3)` seen by camera `T_W_C = T_W_B(t) @ T_B_C` over `[0, duration_s]`.

    Args:
        T_W_B: body pose at trajectory time `t` seconds (e.g. `datasets.synthetic.motion.Trajectory.T_W_B`).
        duration_s: sequence length, s.
        T_B_C: camera pose in the body frame (4x4).
        points_W: static world points (e.g. `World.sample_static_points`).
        seed: seeds noise, outliers, lifetimes and which points get tracked.
        config: the simulated frontend's behaviour.
        t0_ns: stamp of trajectory time 0 (match the IMU's `t0_ns`).
        T_B_C1: a right camera (4x4 in the body frame): every track also gets `xy_right`, NaN where that camera
            does not see its point; noise and outliers as on the left, drawn independently.
    """
    cfg = config or TrackSimConfig()
    rng = np.random.default_rng(seed)
    # Outliers land from their own stream: the same seed gives the same noise with and without them, so an
    # outlier ablation compares outliers, not two noise draws (whose spread `bench/bench_backend_seeds.py` shows).
    outlier_rng = np.random.default_rng([seed, 1])
    fx, fy, cx, cy = cfg.intrinsics
    w, h = cfg.resolution
    active: dict[int, tuple[int, int]] = {}  # point index -> (track id, last frame it may live to)
    next_id = 0
    frames = []
    for i, t_ns in enumerate(frame_times_ns(duration_s, cfg.rate_hz, t0_ns)):
        t_s = (t_ns - t0_ns) * 1e-9
        if any(a <= t_s < b for a, b in cfg.blackouts_s):
            active.clear()
            frames.append(FrameObservations(int(t_ns), np.zeros(0, np.int64), np.zeros((0, 2))))
            continue
        idx, xy = _visible(points_W, T_W_B(t_s) @ T_B_C, cfg)
        visible = set(idx.tolist())
        active = {p: v for p, v in active.items() if p in visible and v[1] >= i}
        fresh = rng.permutation([p for p in idx.tolist() if p not in active])
        for p in fresh[: max(cfg.max_tracks - len(active), 0)]:
            active[int(p)] = (next_id, i + int(rng.exponential(cfg.mean_lifetime_frames)) + 1)
            next_id += 1
        rows = {p: k for k, p in enumerate(idx.tolist())}
        pts = sorted(active)
        exact_left = xy[[rows[p] for p in pts]].reshape(-1, 2) if pts else np.zeros((0, 2))
        obs = _corrupt(exact_left, rng, outlier_rng, cfg)
        ids = np.array([active[p][0] for p in pts], dtype=np.int64)
        right = None
        if T_B_C1 is not None:
            seen, xy1 = _visible(points_W[pts].reshape(-1, 3), T_W_B(t_s) @ T_B_C1, cfg)  # only the tracked points
            exact = np.full((len(pts), 2), np.nan)
            exact[seen] = xy1
            right = _corrupt(exact, rng, outlier_rng, cfg)
        frames.append(FrameObservations(int(t_ns), ids, obs, xy_right=right))
    return frames


def _corrupt(
    xy: np.ndarray, rng: np.random.Generator, outlier_rng: np.random.Generator, cfg: TrackSimConfig
) -> np.ndarray:
    """Exact normalised `xy (n, 2)` with pixel noise (`rng`) and a share replaced by random image points
    (`outlier_rng`; NaN stays)."""
    fx, fy, cx, cy = cfg.intrinsics
    w, h = cfg.resolution
    obs = xy + rng.standard_normal(xy.shape) * cfg.pixel_noise_px / np.array([fx, fy])
    outlier = (rng.random(len(xy)) < cfg.outlier_fraction) & np.isfinite(xy).all(axis=1)
    random_uv = outlier_rng.uniform([0.0, 0.0], [w - 1.0, h - 1.0], size=(int(outlier.sum()), 2))
    obs[outlier] = (random_uv - [cx, cy]) / [fx, fy]
    return obs

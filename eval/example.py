"""A built-in example pair (ground truth + drifting estimate) so `vio eval` can be shown without any data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from eval.trajectory_io import write_tum


def _figure_eight(t: np.ndarray, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions `(N, 3)` and heading-aligned rotations `(N, 3, 3)` of a closed figure-eight flight."""
    w = 2 * np.pi * t / period_s
    p = np.stack([4.0 * np.sin(w), 2.0 * np.sin(2 * w), 1.5 + 0.3 * np.sin(3 * w)], axis=1)
    v = np.gradient(p, t, axis=0)
    yaw = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    R = Rotation.from_euler("zyx", np.stack([yaw, 0.05 * np.sin(w), 0.05 * np.cos(w)], axis=1)).as_matrix()
    return p, R


def make_example(out_dir: str | Path, seed: int = 7, duration_s: float = 40.0) -> tuple[Path, Path]:
    """Write `gt.txt` (200 Hz) and `est.txt` (20 Hz, random-walk drift, own world frame) as TUM; return paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    t_gt = np.arange(0.0, duration_s, 1.0 / 200.0) + 1000.0
    p_gt, R_gt = _figure_eight(t_gt - t_gt[0], duration_s)
    T_gt = np.tile(np.eye(4), (len(t_gt), 1, 1))
    T_gt[:, :3, :3], T_gt[:, :3, 3] = R_gt, p_gt
    step = 10  # 20 Hz estimate
    t_est, T_est = t_gt[::step].copy(), T_gt[::step].copy()
    drift = np.cumsum(rng.normal(0.0, 0.01, size=(len(t_est), 3)), axis=0)
    yaw_drift = np.cumsum(rng.normal(0.0, 0.0005, size=len(t_est)))
    T_est[:, :3, 3] += drift + rng.normal(0.0, 0.01, size=(len(t_est), 3))
    T_est[:, :3, :3] = Rotation.from_euler("z", yaw_drift[:, None]).as_matrix() @ T_est[:, :3, :3]
    # The estimator's world frame differs from the ground truth's by a yaw and an offset.
    T_world = np.eye(4)
    T_world[:3, :3] = Rotation.from_euler("z", 0.7).as_matrix()
    T_world[:3, 3] = [2.0, -1.0, 0.0]
    T_est = T_world @ T_est
    gt_path, est_path = out / "gt.txt", out / "est.txt"
    write_tum(gt_path, t_gt, T_gt)
    write_tum(est_path, t_est, T_est)
    return gt_path, est_path

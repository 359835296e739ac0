"""Trajectory error metrics on associated, aligned pose pairs: ATE, RPE, path length, final drift."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.eval.trajectory import Trajectory


def error_stats(errors: np.ndarray) -> dict[str, float]:
    """rmse, mean, median, std, min, max of an error vector (evo's statistics)."""
    e = np.asarray(errors, dtype=float)
    if e.size == 0:
        return {k: float("nan") for k in ("rmse", "mean", "median", "std", "min", "max")}
    return {
        "rmse": float(np.sqrt(np.mean(e**2))),
        "mean": float(np.mean(e)),
        "median": float(np.median(e)),
        "std": float(np.std(e)),
        "min": float(np.min(e)),
        "max": float(np.max(e)),
    }


def ate_translation(gt: Trajectory, est_aligned: Trajectory) -> np.ndarray:
    """Per-pair absolute position error `(N,)`, metres."""
    return np.linalg.norm(gt.p - est_aligned.p, axis=1)


def ate_rotation_deg(gt: Trajectory, est_aligned: Trajectory) -> np.ndarray | None:
    """Per-pair absolute orientation error `(N,)` in degrees, or None without orientations."""
    if gt.R is None or est_aligned.R is None:
        return None
    R_err = np.einsum("nji,njk->nik", gt.R, est_aligned.R)
    return np.degrees(Rotation.from_matrix(R_err).magnitude())


def rpe_pairs(gt: Trajectory, delta: float, unit: str) -> np.ndarray:
    """Index pairs `(M, 2)` separated by `delta` frames (`unit="frames"`) or `delta` metres of path (`"m"`).

    Metre pairs follow evo: walk along the ground truth and start a new segment each time `delta` is covered.
    """
    n = len(gt)
    if unit == "frames":
        step = max(int(round(delta)), 1)
        i = np.arange(0, n - step)
        return np.stack([i, i + step], axis=1)
    seg = np.linalg.norm(np.diff(gt.p, axis=0), axis=1)
    starts, travelled = [0], 0.0
    for k, d in enumerate(seg, start=1):
        travelled += d
        if travelled >= delta:
            starts.append(k)
            travelled = 0.0
    ids = np.asarray(starts)
    return np.stack([ids[:-1], ids[1:]], axis=1)


def rpe(gt: Trajectory, est_aligned: Trajectory, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Relative pose errors over `pairs`: translation `(M,)` metres and rotation `(M,)` degrees (or None).

    With orientations, E = (T_gt_i^-1 T_gt_j)^-1 (T_est_i^-1 T_est_j); position-only ground truth compares
    the displacement vectors in the aligned world frame instead.
    """
    i, j = pairs[:, 0], pairs[:, 1]
    if not (gt.has_orientation and est_aligned.has_orientation):
        d_gt, d_est = gt.p[j] - gt.p[i], est_aligned.p[j] - est_aligned.p[i]
        return np.linalg.norm(d_gt - d_est, axis=1), None
    T_gt, T_est = gt.as_T(), est_aligned.as_T()
    rel_gt = np.linalg.inv(T_gt[i]) @ T_gt[j]
    rel_est = np.linalg.inv(T_est[i]) @ T_est[j]
    E = np.linalg.inv(rel_gt) @ rel_est
    return np.linalg.norm(E[:, :3, 3], axis=1), np.degrees(Rotation.from_matrix(E[:, :3, :3]).magnitude())


def final_drift(gt: Trajectory, est_aligned: Trajectory) -> float:
    """End-point drift, metres: || (est_end - est_start) - (gt_end - gt_start) ||.

    For a loop (ground truth ends where it starts) this is the distance between the estimate's end and start.
    """
    return float(np.linalg.norm((est_aligned.p[-1] - est_aligned.p[0]) - (gt.p[-1] - gt.p[0])))

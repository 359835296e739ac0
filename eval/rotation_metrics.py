"""Orientation-only scores, for motion whose position says nothing (a camera that only turns): the rotation error
after the best constant rotation, the rotation drift over a run, and the gyro integrated alone as the baseline
vision must beat.

A pose alignment (Umeyama) is undetermined when the positions barely move, so these align rotations only: the
constant `R` minimising the chordal distance `sum ||R_gt_i - R R_est_i||_F^2` (an SVD of `sum R_gt_i R_est_i^T`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def angles_deg(R: np.ndarray) -> np.ndarray:
    """Rotation angle (deg) of each of `R (N, 3, 3)`."""
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    return np.degrees(np.arccos(cos))


def best_constant_rotation(R_gt: np.ndarray, R_est: np.ndarray) -> np.ndarray:
    """The rotation `R` with `R_gt_i ~ R R_est_i` in the chordal least-squares sense, for `(N, 3, 3)` stacks."""
    M = np.einsum("nij,nkj->ik", R_gt, R_est)
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def rotation_rmse_deg(R_gt: np.ndarray, R_est: np.ndarray) -> float:
    """RMSE (deg) of the angles between `R_gt_i` and `R R_est_i` after the best constant rotation `R`."""
    R = best_constant_rotation(R_gt, R_est)
    err = np.einsum("nji,jk,nkl->nil", R_gt, R, R_est)
    return float(np.sqrt(np.mean(angles_deg(err) ** 2)))


def rotation_drift_deg(R_gt: np.ndarray, R_est: np.ndarray) -> float:
    """Angle (deg) between the true and the estimated rotation from the first pose to the last."""
    rel_gt = R_gt[0].T @ R_gt[-1]
    rel_est = R_est[0].T @ R_est[-1]
    return float(angles_deg((rel_gt.T @ rel_est)[None])[0])


def integrate_gyro(
    t_s: np.ndarray, gyro: np.ndarray, bias: np.ndarray, R0: np.ndarray, t_query_s: np.ndarray
) -> np.ndarray:
    """The body orientations `(M, 3, 3)` at `t_query_s` from `R0` at `t_s[0]`, integrating `gyro (N, 3)` (rad/s,
    body frame, sampled at `t_s (N,)`) minus the constant `bias (3,)`, the rate linear between samples (each
    interval's mean rate: second-order accurate). Query times must lie within `t_s`."""
    w = gyro - np.asarray(bias, float)
    dt = np.diff(t_s)
    steps = Rotation.from_rotvec(0.5 * (w[1:] + w[:-1]) * dt[:, None]).as_matrix()
    R = np.empty((len(t_s), 3, 3))
    R[0] = R0
    for i, step in enumerate(steps):
        R[i + 1] = R[i] @ step
    idx = np.clip(np.searchsorted(t_s, t_query_s), 0, len(t_s) - 1)
    prev = np.clip(idx - 1, 0, len(t_s) - 1)
    nearer = np.abs(t_s[prev] - t_query_s) < np.abs(t_s[idx] - t_query_s)
    return R[np.where(nearer, prev, idx)]

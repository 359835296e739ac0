"""Inter-frame camera rotation from the gyroscope: the prior the frontend uses for KLT and 2-point RANSAC."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from vio.types import ImuBatch


def body_rotation(imu: ImuBatch, t0_ns: int, t1_ns: int, bias_gyro: np.ndarray | None = None) -> np.ndarray:
    """`R_B0_B1`: the body rotation from time t0 to t1, integrating bias-corrected gyro samples piecewise.

    Each sample holds until the next one (as preintegration does); the first interval starts at t0.
    """
    if t1_ns <= t0_ns:
        return np.eye(3)
    i0 = max(int(np.searchsorted(imu.t_ns, t0_ns, side="right")) - 1, 0)
    i1 = int(np.searchsorted(imu.t_ns, t1_ns, side="left"))
    t = np.clip(imu.t_ns[i0 : i1 + 1], t0_ns, t1_ns).astype(np.int64)
    if len(t) == 0:
        return np.eye(3)
    edges = np.concatenate([[t0_ns], t[1:], [t1_ns]]) if t[0] > t0_ns else np.concatenate([t, [t1_ns]])
    dt = np.diff(edges) * 1e-9
    omega = imu.gyro[i0 : i0 + len(dt)] - (0.0 if bias_gyro is None else bias_gyro)
    R = Rotation.identity()
    for w, h in zip(omega, dt, strict=True):
        R = R * Rotation.from_rotvec(w * h)
    return R.as_matrix()


def camera_rotation(R_B0_B1: np.ndarray, T_B_C: np.ndarray) -> np.ndarray:
    """`R_C1_C0` (previous camera frame to the current one) from the body rotation `R_B0_B1`."""
    R_B_C = T_B_C[:3, :3]
    return R_B_C.T @ R_B0_B1.T @ R_B_C

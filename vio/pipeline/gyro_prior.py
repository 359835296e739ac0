"""Inter-frame camera rotation from the gyroscope: the prior the frontend uses for KLT and 2-point RANSAC."""

from __future__ import annotations

import numpy as np

from mdvio.backend.init_alignment import gyro_rotation, held_samples
from mdvio.types import ImuBatch


def body_rotation(imu: ImuBatch, t0_ns: int, t1_ns: int, bias_gyro: np.ndarray | None = None) -> np.ndarray:
    """`R_B0_B1`: the body rotation from time t0 to t1, integrating bias-corrected gyro samples piecewise.

    Each sample holds until the next one (as preintegration does); the first interval starts at t0. The moving
    start's integrator (`backend.init_alignment`), so the frontend's prior and the start's gyro rotations agree.
    """
    if t1_ns <= t0_ns or len(imu) == 0:
        return np.eye(3)
    gyro, _, dt = held_samples(imu, t0_ns, t1_ns)
    return gyro_rotation(gyro, dt, np.zeros(3) if bias_gyro is None else bias_gyro)


def camera_rotation(R_B0_B1: np.ndarray, T_B_C: np.ndarray) -> np.ndarray:
    """`R_C1_C0` (previous camera frame to the current one) from the body rotation `R_B0_B1`."""
    R_B_C = T_B_C[:3, :3]
    return R_B_C.T @ R_B0_B1.T @ R_B_C

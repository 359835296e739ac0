"""A calibrated camera or IMU: its model, where it sits on the body (`T_B_S`), its rate and time offset."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mdvio.calib.camera import CameraModel
from mdvio.calib.imu_noise import ImuNoise
from mdvio.calib.transform import inv_T


@dataclass(eq=False)
class CameraSensor:
    """A camera on the body: `T_B_C` (4x4, camera -> body, EuRoC's `T_BS`), frame rate, and the Kalibr time
    offset `timeshift_cam_imu_s` (t_imu = t_cam + timeshift_cam_imu_s)."""

    camera: CameraModel
    T_B_C: np.ndarray
    rate_hz: float
    timeshift_cam_imu_s: float = 0.0
    name: str = "cam0"

    def __post_init__(self) -> None:
        self.T_B_C = np.asarray(self.T_B_C, dtype=float).reshape(4, 4)
        self.rate_hz = float(self.rate_hz)
        self.timeshift_cam_imu_s = float(self.timeshift_cam_imu_s)

    @property
    def T_C_B(self) -> np.ndarray:
        """Body -> camera, Kalibr's `T_cam_imu` when the body is the IMU."""
        return inv_T(self.T_B_C)


@dataclass(eq=False)
class ImuSensor:
    """An IMU on the body: its noise model and `T_B_I` (4x4, IMU -> body; identity when the body is the IMU)."""

    noise: ImuNoise
    T_B_I: np.ndarray = field(default_factory=lambda: np.eye(4))
    name: str = "imu0"

    def __post_init__(self) -> None:
        self.T_B_I = np.asarray(self.T_B_I, dtype=float).reshape(4, 4)

    @property
    def rate_hz(self) -> float:
        """Sample rate in Hz (from the noise model, where EuRoC and Kalibr keep it)."""
        return self.noise.rate_hz

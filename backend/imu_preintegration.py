"""GTSAM IMU preintegration: parameters from the IMU calibration and zero-order-hold integration of a batch."""

from __future__ import annotations

import gtsam
import numpy as np

from calib.imu_noise import ImuNoise
from vio.types import ImuBatch


def preintegration_params(noise: ImuNoise, scale: float = 1.0, integration_sigma: float = 1e-4):
    """`PreintegrationCombinedParams` with gravity along world -z and the (scaled) noise densities.

    Continuous-time densities are what GTSAM expects (it multiplies by 1/dt itself).
    """
    n = noise.scaled(scale)
    params = gtsam.PreintegrationCombinedParams.MakeSharedU(noise.gravity)
    eye = np.eye(3)
    params.setGyroscopeCovariance(n.gyro_noise_density**2 * eye)
    params.setAccelerometerCovariance(n.accel_noise_density**2 * eye)
    params.setBiasOmegaCovariance(n.gyro_random_walk**2 * eye)
    params.setBiasAccCovariance(n.accel_random_walk**2 * eye)
    params.setIntegrationCovariance(integration_sigma**2 * eye)
    return params


def integrate(pim, imu: ImuBatch, t0_ns: int, t1_ns: int) -> None:
    """Integrate `imu` over `[t0_ns, t1_ns)` into `pim`.

    Between two samples the mean of both is applied (midpoint rule): holding the earlier sample instead biases
    the integrated rotation by half a sample period of angular acceleration, a visible drift at 200 Hz.
    Before the first / after the last sample, the nearest sample is held.
    """
    if t1_ns <= t0_ns or len(imu) == 0:
        return
    i0 = max(int(np.searchsorted(imu.t_ns, t0_ns, side="right")) - 1, 0)
    i1 = int(np.searchsorted(imu.t_ns, t1_ns, side="left"))
    for i in range(i0, max(i1, i0 + 1)):
        start = max(int(imu.t_ns[i]), t0_ns)
        nxt = min(i + 1, len(imu) - 1)
        end = min(int(imu.t_ns[i + 1]) if i + 1 < len(imu) else t1_ns, t1_ns)
        if end > start:
            accel = 0.5 * (imu.accel[i] + imu.accel[nxt])
            gyro = 0.5 * (imu.gyro[i] + imu.gyro[nxt])
            pim.integrateMeasurement(accel, gyro, (end - start) * 1e-9)


def make_pim(params, bias: gtsam.imuBias.ConstantBias):
    """A fresh `PreintegratedCombinedMeasurements` linearised at `bias`."""
    return gtsam.PreintegratedCombinedMeasurements(params, bias)

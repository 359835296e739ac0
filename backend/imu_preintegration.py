"""GTSAM IMU preintegration: parameters from the IMU calibration and second-order (midpoint) integration of a batch."""

from __future__ import annotations

import gtsam
import numpy as np

from mdvio.calib.imu_noise import ImuNoise
from mdvio.types import ImuBatch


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


def midpoint_sample(imu: ImuBatch, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Specific force and rate to hold over sample interval `[t_i, t_i+1)`, second-order accurate.

    GTSAM applies one (accel, gyro) pair over the interval with the body attitude at its start. The mean rate
    of both samples gives the interval's rotation; the mean specific force must be taken in the frame at `t_i`,
    so sample i+1's is rotated back by that rotation first. Averaging the raw samples instead (they live in
    frames `omega dt` apart) errs by `0.5 omega dt x f` (~0.01 m/s^2 at 1 rad/s, 200 Hz: 1 mm/s per 0.1 s).
    """
    j = min(i + 1, len(imu) - 1)
    gyro = 0.5 * (imu.gyro[i] + imu.gyro[j])
    dt = (int(imu.t_ns[j]) - int(imu.t_ns[i])) * 1e-9
    R_i_j = gtsam.Rot3.Expmap(gyro * dt).matrix()
    return 0.5 * (imu.accel[i] + R_i_j @ imu.accel[j]), gyro


def integrate(pim, imu: ImuBatch, t0_ns: int, t1_ns: int) -> None:
    """Integrate `imu` over `[t0_ns, t1_ns)` into `pim`, each sample interval by `midpoint_sample`.

    Holding the earlier sample instead (zero-order hold) leaves an O(dt) error, the midpoint an O(dt^2) one
    (`tests/backend/test_synthetic_tracks.py::test_midpoint_preintegration_matches_the_true_motion` measures both).
    Before the first / after the last sample, the nearest sample is held.
    """
    if t1_ns <= t0_ns or len(imu) == 0:
        return
    i0 = max(int(np.searchsorted(imu.t_ns, t0_ns, side="right")) - 1, 0)
    i1 = int(np.searchsorted(imu.t_ns, t1_ns, side="left"))
    for i in range(i0, max(i1, i0 + 1)):
        start = max(int(imu.t_ns[i]), t0_ns)
        end = min(int(imu.t_ns[i + 1]) if i + 1 < len(imu) else t1_ns, t1_ns)
        if end > start:
            accel, gyro = midpoint_sample(imu, i)
            pim.integrateMeasurement(accel, gyro, (end - start) * 1e-9)


def make_pim(params, bias: gtsam.imuBias.ConstantBias):
    """A fresh `PreintegratedCombinedMeasurements` linearised at `bias`."""
    return gtsam.PreintegratedCombinedMeasurements(params, bias)

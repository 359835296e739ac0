"""The IMU noise model the preintegration gets: the datasheet inflated for vibration, the gyro's white noise by its
own factor on top."""

from __future__ import annotations

import numpy as np

from mdvio.backend.config import BackendConfig
from mdvio.backend.estimator import NOMINAL_FOCAL_PX, VioEstimator
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0
from mdvio.tunables import replaced


def _covariances(config: BackendConfig) -> tuple[float, float, float, float]:
    p = VioEstimator(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE, config).params
    diag = [np.diag(m)[0] for m in (p.getGyroscopeCovariance(), p.getAccelerometerCovariance())]
    diag += [np.diag(m)[0] for m in (p.getBiasOmegaCovariance(), p.getBiasAccCovariance())]
    return tuple(np.sqrt(diag))


def test_the_gyro_white_noise_has_its_own_scale():
    n = EUROC_IMU_NOISE
    gyro, accel, gyro_walk, accel_walk = _covariances(replaced(BackendConfig(), imu={"imu_noise_scale": 5.0}))
    assert np.isclose(gyro, 5 * n.gyro_noise_density)  # the default: inflated as the rest
    assert np.isclose(accel, 5 * n.accel_noise_density)
    assert np.isclose(gyro_walk, 5 * n.gyro_random_walk) and np.isclose(accel_walk, 5 * n.accel_random_walk)
    datasheet = _covariances(replaced(BackendConfig(), imu={"imu_noise_scale": 5.0, "gyro_noise_scale": 0.2}))
    assert np.isclose(datasheet[0], n.gyro_noise_density)
    assert np.allclose(datasheet[1:], (accel, gyro_walk, accel_walk))


def test_the_stillness_tests_keep_the_inflated_gyro_sigma():
    # a standing MAV's motors shake the gyro beyond its datasheet: stillness is judged against the inflated model
    config = replaced(BackendConfig(), imu={"gyro_noise_scale": 0.2})
    est = VioEstimator(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE, config)
    scale = BackendConfig().imu.imu_noise_scale
    assert np.isclose(est.imu_sigmas[0], scale * EUROC_IMU_NOISE.gyro_noise_density * np.sqrt(EUROC_IMU_NOISE.rate_hz))

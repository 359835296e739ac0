"""The simulated IMU against the ground truth, through GTSAM preintegration, and its noise statistics."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE
from mdvio.calib.imu_noise import ImuNoise
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import make_trajectory

HORIZON_S = 2.0


def _params(noise: ImuNoise) -> gtsam.PreintegrationParams:
    params = gtsam.PreintegrationParams.MakeSharedU(noise.gravity)
    params.setGyroscopeCovariance(np.eye(3) * noise.gyro_noise_density**2)
    params.setAccelerometerCovariance(np.eye(3) * noise.accel_noise_density**2)
    params.setIntegrationCovariance(np.eye(3) * 1e-12)
    return params


def _preintegrate(gyro, accel, dt, noise, bias, midpoint: bool) -> gtsam.PreintegratedImuMeasurements:
    """Zero-order hold of sample k over [t_k, t_k+1), or a second-order scheme: the mean rate of samples k and
    k+1, and the mean specific force with sample k+1 rotated into the body frame at t_k (GTSAM applies the
    interval's acceleration in the frame at its start)."""
    if midpoint:
        gyro_mid = 0.5 * (gyro[:-1] + gyro[1:])
        dR = np.stack([gtsam.Rot3.Expmap(w * dt).matrix() for w in gyro_mid])
        gyro, accel = gyro_mid, 0.5 * (accel[:-1] + np.einsum("nij,nj->ni", dR, accel[1:]))
    else:
        gyro, accel = gyro[:-1], accel[:-1]
    pim = gtsam.PreintegratedImuMeasurements(_params(noise), bias)
    for w, a in zip(gyro, accel, strict=True):
        pim.integrateMeasurement(a, w, dt)
    return pim


def _true_state(traj, t: float) -> gtsam.NavState:
    m = traj.sample(np.array([t]))
    return gtsam.NavState(gtsam.Rot3(m.R_W_B[0]), m.p_W[0], m.v_W[0])


@pytest.mark.parametrize("style", ["handheld", "car", "mav"])
def test_noise_free_imu_reproduces_the_ground_truth_pose(style: str) -> None:
    traj = make_trajectory(style, HORIZON_S, seed=11)
    sim = simulate_imu(traj, EUROC_IMU_NOISE, seed=0, noise_free=True)
    n = int(round(HORIZON_S * EUROC_IMU_NOISE.rate_hz)) + 1
    assert len(sim.imu) == n
    pim = _preintegrate(
        sim.imu.gyro,
        sim.imu.accel,
        1.0 / EUROC_IMU_NOISE.rate_hz,
        EUROC_IMU_NOISE,
        gtsam.imuBias.ConstantBias(),
        midpoint=True,
    )
    predicted = pim.predict(_true_state(traj, 0.0), gtsam.imuBias.ConstantBias())
    truth = _true_state(traj, HORIZON_S)
    travelled = np.linalg.norm(truth.position() - _true_state(traj, 0.0).position())
    assert travelled > 1.0  # the check means something only if the body moved
    assert np.linalg.norm(predicted.position() - truth.position()) < 1e-3
    angle_deg = np.degrees(np.linalg.norm(gtsam.Rot3.Logmap(predicted.attitude().between(truth.attitude()))))
    assert angle_deg < 0.01


def test_noise_free_accel_is_gravity_when_still() -> None:
    traj = make_trajectory("handheld", 2.0, seed=1, static_start_s=1.0)
    sim = simulate_imu(traj, EUROC_IMU_NOISE, seed=0, noise_free=True)
    still = sim.imu.t_ns < 0.9e9
    np.testing.assert_allclose(np.linalg.norm(sim.imu.accel[still], axis=1), EUROC_IMU_NOISE.gravity, atol=1e-12)
    np.testing.assert_allclose(sim.imu.gyro[still], 0.0, atol=1e-15)


def test_noise_and_bias_walk_have_the_given_densities() -> None:
    noise = EUROC_IMU_NOISE
    traj = make_trajectory("mav", 60.0, seed=4)
    clean = simulate_imu(traj, noise, seed=0, noise_free=True)
    sim = simulate_imu(traj, noise, seed=9, t0_ns=1_403_715_273_262_142_976)
    np.testing.assert_array_equal(sim.imu.t_ns - sim.imu.t_ns[0], clean.imu.t_ns)
    white_gyro = sim.imu.gyro - clean.imu.gyro - sim.bias_gyro
    white_accel = sim.imu.accel - clean.imu.accel - sim.bias_accel
    n = len(white_gyro)  # 12001 samples x 3 axes: the std estimate is good to ~1 % (1 sigma)
    assert n == 12001
    np.testing.assert_allclose(white_gyro.std(0), noise.gyro_noise_density * np.sqrt(noise.rate_hz), rtol=0.04)
    np.testing.assert_allclose(white_accel.std(0), noise.accel_noise_density * np.sqrt(noise.rate_hz), rtol=0.04)
    dt = 1.0 / noise.rate_hz
    np.testing.assert_allclose(np.diff(sim.bias_gyro, axis=0).std(0), noise.gyro_random_walk * np.sqrt(dt), rtol=0.04)
    np.testing.assert_allclose(np.diff(sim.bias_accel, axis=0).std(0), noise.accel_random_walk * np.sqrt(dt), rtol=0.04)


def test_preintegration_error_matches_the_predicted_covariance() -> None:
    """White noise only (no bias walk): the 9-d preintegration error is chi-square with 9 dof under GTSAM's
    covariance, so its mean over seeds is 9 (std of the mean sqrt(2*9/N))."""
    noise = ImuNoise(EUROC_IMU_NOISE.gyro_noise_density * 5, 0.0, EUROC_IMU_NOISE.accel_noise_density * 5, 0.0)
    traj = make_trajectory("handheld", HORIZON_S, seed=21)
    dt = 1.0 / noise.rate_hz
    clean = simulate_imu(traj, noise, seed=0, noise_free=True)
    zero = gtsam.imuBias.ConstantBias()
    reference = _preintegrate(clean.imu.gyro, clean.imu.accel, dt, noise, zero, midpoint=False)
    cov_inv = np.linalg.inv(reference.preintMeasCov())
    x0 = _true_state(traj, 0.0)
    ref_state = reference.predict(x0, zero)
    nees = []
    for seed in range(40):
        sim = simulate_imu(traj, noise, seed=seed, bias_gyro0=np.zeros(3), bias_accel0=np.zeros(3))
        pim = _preintegrate(sim.imu.gyro, sim.imu.accel, dt, noise, zero, midpoint=False)
        # Error in the preintegrated (delta R, delta p, delta v) tangent space at the reference.
        err = ref_state.localCoordinates(pim.predict(x0, zero))
        err_delta = _nav_error_to_delta(x0, ref_state, err)
        nees.append(err_delta @ cov_inv @ err_delta)
    mean_nees = float(np.mean(nees))
    assert 9 - 3 * np.sqrt(18 / 40) < mean_nees < 9 + 3 * np.sqrt(18 / 40), mean_nees


def _nav_error_to_delta(x0: gtsam.NavState, x1: gtsam.NavState, err: np.ndarray) -> np.ndarray:
    """NavState local coordinates (rotation, position, velocity in the body frame of x1) -> GTSAM's preintegration
    order and frame (delta R in the body frame at t1, delta p and delta v in the body frame at t0)."""
    R0T_R1 = x0.attitude().between(x1.attitude()).matrix()
    return np.concatenate([err[:3], R0T_R1 @ err[3:6], R0T_R1 @ err[6:9]])

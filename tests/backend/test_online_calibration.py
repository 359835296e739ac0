"""The online calibration on tracks projected from a known trajectory: it finds an offset and an extrinsic rotation
the calibration does not state, and keeps the calibration where the motion says nothing (a standing start)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mdvio.backend.config import CalibrationConfig
from mdvio.backend.online_calibration import GyroIntegral, OnlineCalibration
from mdvio.backend.two_view_rotation import relative_rotation
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0
from mdvio.calib.transform import extrinsic_error_T
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import make_trajectory

FOCAL = 460.0
RATE_HZ = 20.0


def _feed(
    calibration: OnlineCalibration,
    traj,
    T_B_C_true: np.ndarray,
    offset_s: float,
    seed: int,
    duration_s: float,
    first_frame: int = 0,
) -> None:
    """Project a cloud of points around the path into the true camera at IMU time `t_cam + offset_s`, and feed
    each frame's visible points (0.5 px noise) with its camera stamp."""
    rng = np.random.default_rng(seed)
    centre = traj.sample(np.linspace(0, duration_s, 50)).p_W
    points = centre[rng.integers(0, len(centre), 4000)] + rng.uniform(-12, 12, (4000, 3))
    for k in range(first_frame, int(duration_s * RATE_HZ)):
        t_cam = 0.05 + k / RATE_HZ
        t_imu = float(np.clip(t_cam + offset_s, 0.0, duration_s))
        T_W_C = traj.sample(np.array([t_imu])).T_W_B()[0] @ T_B_C_true
        p_C = (points - T_W_C[:3, 3]) @ T_W_C[:3, :3]
        xy = p_C[:, :2] / p_C[:, 2:3]
        visible = np.flatnonzero((p_C[:, 2] > 1.0) & (np.abs(xy) < 0.7).all(axis=1))
        noisy = xy[visible] + rng.normal(0.0, 0.5 / FOCAL, (len(visible), 2))
        calibration.add_frame(t_cam, visible, noisy)


def _run(offset_s: float, T_err: np.ndarray, cfg: CalibrationConfig, static_s: float = 0.0, duration_s=12.0):
    traj = make_trajectory("handheld", duration_s, seed=3, static_start_s=static_s)
    imu = simulate_imu(traj, EUROC_IMU_NOISE, seed=3).imu
    T_B_C_stated = EUROC_T_B_C0 @ T_err
    calibration = OnlineCalibration(cfg, imu, T_B_C_stated[:3, :3], FOCAL, EUROC_IMU_NOISE.gyro_noise_density, 0.0)
    _feed(calibration, traj, EUROC_T_B_C0, offset_s, seed=4, duration_s=duration_s)
    return calibration


@pytest.mark.parametrize("offset_s", [0.015, -0.030])
def test_offset_found_within_a_millisecond(offset_s):
    calibration = _run(offset_s, np.eye(4), CalibrationConfig(time_offset=True))
    at_10s = min(calibration.history, key=lambda e: abs(e.t_s - 10.0))
    assert abs(at_10s.time_offset_s - offset_s) < 1e-3
    assert at_10s.time_offset_sigma_s < 1e-3
    assert calibration.beyond_prior() == ["time_offset"]  # the file's 0 contradicted
    assert calibration.time_offset_s() == calibration.estimate.time_offset_s  # and the smoother has the estimate
    assert not calibration.holding(12.0)


def test_extrinsic_rotation_found_within_a_third_of_a_degree():
    T_err = extrinsic_error_T((2.0, 2.0, 2.0))
    cfg = CalibrationConfig(extrinsic_rotation=True)
    calibration = _run(0.0, T_err, cfg)
    # the correction undoes the error: R_B_C(stated) Exp(c) = R_B_C(true)
    err = Rotation.from_rotvec(calibration.estimate.rotation_correction) * Rotation.from_matrix(T_err[:3, :3])
    assert np.degrees(err.magnitude()) < 0.3
    assert calibration.beyond_prior() == ["extrinsic_rotation"]
    # the smoother gets the true camera's bearings as the stated camera sees them: f_stated = R_err^T f_true
    xy = np.array([[0.1, -0.2], [0.0, 0.0], [-0.4, 0.3]])
    f = np.column_stack([xy, np.ones(3)]) @ T_err[:3, :3]
    assert np.allclose(calibration.corrected_bearings(xy), f[:, :2] / f[:, 2:3], atol=np.radians(0.3))


def test_a_standing_camera_keeps_the_prior():
    cfg = CalibrationConfig(time_offset=True, extrinsic_rotation=True)
    calibration = _run(0.02, extrinsic_error_T((2.0, 0.0, 0.0)), cfg, static_s=20.0, duration_s=6.0)
    est = calibration.estimate
    assert est is not None and est.n_pairs > 10
    assert est.time_offset_s == pytest.approx(0.0, abs=1e-4)  # the calibration's, not the truth's 20 ms
    assert est.time_offset_sigma_s == pytest.approx(cfg.time_offset_sigma_s, rel=0.01)
    # the rotation the motion cannot see stays as uncertain as the prior, and the smoother keeps the calibration
    assert np.all(est.rotation_sigma > 0.9 * np.radians(cfg.extrinsic_rotation_sigma_deg))
    assert calibration.time_offset_s() == 0.0
    assert np.array_equal(calibration.rotation_correction(), np.eye(3))
    # the smoother waited for an estimate the first hold_s, then started without one
    assert not calibration.holding(0.05 + cfg.hold_s)
    assert not calibration.holding(1.0)  # the hold is over once, for good
    assert not calibration.offset_applied
    assert calibration.beyond_prior() == []


def test_the_smoother_waits_for_the_first_offset_estimate():
    cfg = CalibrationConfig(time_offset=True)
    traj = make_trajectory("handheld", 4.0, seed=3)
    imu = simulate_imu(traj, EUROC_IMU_NOISE, seed=3).imu
    calibration = OnlineCalibration(cfg, imu, EUROC_T_B_C0[:3, :3], FOCAL, EUROC_IMU_NOISE.gyro_noise_density, 0.0)
    assert not calibration.holding(0.0)  # no frame yet: nothing to wait for
    _feed(calibration, traj, EUROC_T_B_C0, 0.02, seed=4, duration_s=0.5)
    assert calibration.holding(0.55) and calibration.time_offset_s() == 0.0
    _feed(calibration, traj, EUROC_T_B_C0, 0.02, seed=4, duration_s=2.8, first_frame=10)
    assert calibration.offset_applied and not calibration.holding(2.85)  # before hold_s: the estimate ended it
    assert abs(calibration.time_offset_s() - 0.02) < 2e-3


def test_gyro_integral_matches_the_trajectory():
    traj = make_trajectory("handheld", 3.0, seed=5)
    imu = simulate_imu(traj, EUROC_IMU_NOISE, seed=5, noise_free=True).imu
    ta, tb = np.array([0.513, 1.2]), np.array([0.8137, 2.0])
    R = GyroIntegral(imu).relative(ta, tb, np.zeros(3))
    R_true = [
        traj.sample(np.array([a])).R_W_B[0].T @ traj.sample(np.array([b])).R_W_B[0] for a, b in zip(ta, tb, strict=True)
    ]
    for got, want in zip(R, R_true, strict=True):
        assert np.degrees(Rotation.from_matrix(got.T @ want).magnitude()) < 2e-3


def test_two_view_rotation_with_and_without_parallax():
    rng = np.random.default_rng(0)
    p0 = np.column_stack([rng.uniform(-8, 8, 300), rng.uniform(-4, 4, 300), rng.uniform(4, 30, 300)])
    R = Rotation.from_rotvec([0.01, -0.02, 0.005]).as_matrix()
    sigma = 0.5 / FOCAL
    for t, rotation_only in ((np.array([0.05, 0.0, -0.5]), False), (np.zeros(3), True)):
        p1 = p0 @ R.T + t
        xy0 = p0[:, :2] / p0[:, 2:3] + rng.normal(0, sigma, (300, 2))
        xy1 = p1[:, :2] / p1[:, 2:3] + rng.normal(0, sigma, (300, 2))
        xy1[:30] += 0.03  # a tenth of the points on something that moved
        start = Rotation.from_rotvec([0.011, -0.019, 0.0045]).as_matrix()  # the gyro's, off by 0.07 deg
        got = relative_rotation(xy0, xy1, start, sigma * np.sqrt(2))
        assert got is not None and got.rotation_only == rotation_only
        err = Rotation.from_matrix(got.R_1_0 @ R.T).as_rotvec()
        assert np.all(np.abs(err) < 4 * np.sqrt(np.diag(got.cov)) + 1e-5)
        assert 250 <= got.n_inliers <= 290  # movers along their epipolar line are indistinguishable
    # a frame where most points moved: no rotation rather than a wrong one
    assert relative_rotation(xy0, xy1 + rng.normal(0, 0.05, xy1.shape), start, sigma) is None

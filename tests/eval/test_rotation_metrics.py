"""Rotation-only scores: alignment by the best constant rotation, drift, the gyro integrated alone."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.eval.rotation_metrics import (
    best_constant_rotation,
    integrate_gyro,
    rotation_drift_deg,
    rotation_rmse_deg,
)


def test_a_constant_offset_is_aligned_away_and_a_drift_is_not():
    rng = np.random.default_rng(0)
    R_gt = Rotation.from_rotvec(rng.normal(0.0, 0.5, (50, 3))).as_matrix()
    offset = Rotation.from_euler("xyz", [20.0, -5.0, 90.0], degrees=True).as_matrix()
    R_est = np.einsum("ij,njk->nik", offset.T, R_gt)  # R_gt = offset R_est
    assert np.allclose(best_constant_rotation(R_gt, R_est), offset, atol=1e-9)
    assert rotation_rmse_deg(R_gt, R_est) < 1e-6
    assert rotation_drift_deg(R_gt, R_est) < 1e-6
    # a drift growing to 1 deg about z: neither score forgives it
    drift = Rotation.from_rotvec(np.outer(np.linspace(0.0, np.radians(1.0), 50), [0, 0, 1])).as_matrix()
    R_drifting = np.einsum("nij,njk->nik", R_est, drift)
    assert abs(rotation_drift_deg(R_gt, R_drifting) - 1.0) < 1e-6
    assert 0.2 < rotation_rmse_deg(R_gt, R_drifting) < 0.5


def test_a_constant_rate_integrates_exactly_and_the_bias_is_taken_off():
    t_s = np.arange(0.0, 10.0 + 1e-9, 0.005)
    rate = np.array([0.1, -0.2, 0.3])
    bias = np.array([0.01, 0.02, -0.01])
    gyro = np.tile(rate + bias, (len(t_s), 1))
    R = integrate_gyro(t_s, gyro, bias, np.eye(3), np.array([0.0, 5.0, 10.0]))
    expected = Rotation.from_rotvec(np.outer([0.0, 5.0, 10.0], rate)).as_matrix()
    assert np.allclose(R, expected, atol=1e-9)

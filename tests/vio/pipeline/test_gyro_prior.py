"""The gyro rotation prior equals the true relative rotation of a synthetic trajectory."""

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.vio.pipeline.gyro_prior import body_rotation, camera_rotation


def test_integrated_gyro_matches_true_rotation():
    traj = make_trajectory("handheld", 4.0, seed=3)
    sim = simulate_imu(traj, EUROC_IMU_NOISE, seed=3, noise_free=True)
    t0_ns, t1_ns = 1_000_000_000, 1_050_000_000  # one 20 Hz frame interval
    R_B0_B1 = body_rotation(sim.imu, t0_ns, t1_ns)
    R0, R1 = traj.T_W_B(t0_ns * 1e-9)[:3, :3], traj.T_W_B(t1_ns * 1e-9)[:3, :3]
    true = R0.T @ R1
    angle_err = Rotation.from_matrix(true.T @ R_B0_B1).magnitude()
    assert Rotation.from_matrix(true).magnitude() > 1e-3  # the body does rotate in 50 ms
    # Zero-order hold over 5 ms samples; 0.05 deg is 0.4 px at a 460 px focal length: ample for a KLT prior.
    assert np.degrees(angle_err) < 0.05
    R_B_C = EUROC_T_B_C0[:3, :3]
    true_cam = (R1 @ R_B_C).T @ (R0 @ R_B_C)  # R_C1_C0 = R_C1_W R_W_C0
    np.testing.assert_allclose(camera_rotation(true, EUROC_T_B_C0), true_cam, atol=1e-12)


def test_bias_is_removed():
    traj = make_trajectory("handheld", 2.0, seed=4, static_start_s=2.0)
    sim = simulate_imu(traj, EUROC_IMU_NOISE, seed=4, noise_free=True)
    sim.imu.gyro[:] += [0.01, -0.02, 0.03]
    R = body_rotation(sim.imu, 0, 500_000_000, bias_gyro=np.array([0.01, -0.02, 0.03]))
    assert Rotation.from_matrix(R).magnitude() < 1e-6
    assert Rotation.from_matrix(body_rotation(sim.imu, 0, 500_000_000)).magnitude() > 0.01

"""Hard-motion trajectories: a camera turning about its fixed centre, whip pans, mid-run stops; all analytic."""

from __future__ import annotations

import numpy as np
import pytest

from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0
from mdvio.datasets.synthetic.hard_motion import make_rotation_trajectory
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import STATIC_START_RAMP_S, make_trajectory
from mdvio.eval.rotation_metrics import angles_deg, integrate_gyro

T_B_C = EUROC_T_B_C0[:3, 3]


def _finite_difference_errors(traj, t: np.ndarray, h: float = 1e-5) -> tuple[float, float, float]:
    """Largest gap between the analytic v, a, omega and central differences of p, v, R."""
    m, mp, mm = traj.sample(t), traj.sample(t + h), traj.sample(t - h)
    dR = (mp.R_W_B - mm.R_W_B) / (2 * h)
    W = np.einsum("nji,njk->nik", m.R_W_B, dR)
    omega = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    return (
        float(np.abs((mp.p_W - mm.p_W) / (2 * h) - m.v_W).max()),
        float(np.abs((mp.v_W - mm.v_W) / (2 * h) - m.a_W).max()),
        float(np.abs(omega - m.omega_B).max()),
    )


@pytest.mark.parametrize("style", ["rotation", "pan"])
def test_the_camera_centre_stays_put_and_the_derivatives_are_exact(style):
    traj = make_rotation_trajectory(style, 30.0, 2, T_B_C, static_start_s=1.5, stops=((12.0, 4.0),))
    t = np.linspace(0.1, 29.9, 1500)
    m = traj.sample(t)
    centre = m.p_W + np.einsum("nij,j->ni", m.R_W_B, T_B_C)
    assert np.abs(centre - centre[0]).max() < 1e-12
    dv, da, dw = _finite_difference_errors(traj, t)
    assert dv < 1e-6 and da < 1e-3 and dw < 1e-5  # differences of order h (kinks in the jerk), analytic values
    assert angles_deg(np.einsum("ji,njk->nik", m.R_W_B[0], m.R_W_B)).max() > 10.0  # it does turn


def test_whip_pans_reach_300_deg_per_second():
    traj = make_rotation_trajectory("pan", 20.0, 1, T_B_C, static_start_s=1.5)
    rate = np.degrees(np.linalg.norm(traj.sample(np.linspace(0.0, 20.0, 20001)).omega_B, axis=1))
    assert 300.0 < rate.max() < 400.0
    assert np.median(rate) < 60.0  # between pans the camera looks about slowly


def test_a_stop_halts_the_body_and_the_imu_says_so():
    traj = make_trajectory("car", 25.0, 3, static_start_s=1.0, stops=((10.0, 8.0),))
    still_from, still_to = 10.0 + STATIC_START_RAMP_S, 10.0 + STATIC_START_RAMP_S + 8.0
    m = traj.sample(np.linspace(still_from, still_to, 200))
    assert np.abs(m.v_W).max() == 0.0 and np.abs(m.omega_B).max() == 0.0
    moving = traj.sample(np.array([9.0, still_to + 2.0]))
    assert (np.linalg.norm(moving.v_W, axis=1) > 1.0).all()
    dv, da, dw = _finite_difference_errors(traj, np.linspace(8.0, 22.0, 1400))
    assert dv < 1e-6 and da < 1e-3 and dw < 1e-5


def test_the_gyro_of_a_whip_pan_integrates_back_to_the_truth():
    traj = make_rotation_trajectory("pan", 10.0, 4, T_B_C, static_start_s=1.0)
    imu = simulate_imu(traj, EUROC_IMU_NOISE, seed=4, noise_free=True).imu
    t_s = imu.t_ns * 1e-9
    t_query = np.linspace(0.0, 10.0, 101)
    R = integrate_gyro(t_s, imu.gyro, np.zeros(3), traj.T_W_B(0.0)[:3, :3], t_query)
    err = angles_deg(np.einsum("nji,njk->nik", R, traj.sample(t_query).R_W_B))
    assert err.max() < 0.01  # 80 deg pans at 200 Hz, second-order integration

"""The synthetic trajectories: exact derivatives, loop closure, static start, seeding, excitation."""

from __future__ import annotations

import numpy as np
import pytest

from mdvio.datasets.synthetic.motion import STYLES, make_trajectory
from mdvio.errors import MdvioError

STEP_S = 1e-4


def _central_difference(f, t: np.ndarray) -> np.ndarray:
    return (f(t + STEP_S) - f(t - STEP_S)) / (2 * STEP_S)


@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("static_start_s", [0.0, 1.5])
def test_velocity_acceleration_and_rate_are_the_derivatives(style: str, static_start_s: float) -> None:
    traj = make_trajectory(style, 8.0, seed=3, static_start_s=static_start_s)
    t = np.linspace(0.05, 7.95, 300)
    m = traj.sample(t)
    v_num = _central_difference(lambda s: traj.sample(s).p_W, t)
    a_num = _central_difference(lambda s: traj.sample(s).v_W, t)
    dR = _central_difference(lambda s: traj.sample(s).R_W_B, t)
    Omega = np.einsum("nji,njk->nik", m.R_W_B, dR)  # R^T dR/dt = [omega_B]x
    omega_num = np.stack([Omega[:, 2, 1], Omega[:, 0, 2], Omega[:, 1, 0]], axis=1)
    # Central differences with h = 1e-4 s are accurate to ~h^2 * third derivative, i.e. ~1e-7 here.
    np.testing.assert_allclose(m.v_W, v_num, atol=1e-5)
    np.testing.assert_allclose(m.a_W, a_num, atol=1e-5)
    np.testing.assert_allclose(m.omega_B, omega_num, atol=1e-5)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", m.R_W_B, m.R_W_B), np.tile(np.eye(3), (300, 1, 1)), atol=1e-12)


@pytest.mark.parametrize("style", STYLES)
def test_loop_ends_at_its_start_pose(style: str) -> None:
    traj = make_trajectory(style, 20.0, seed=5, loop=True, static_start_s=1.0)
    np.testing.assert_allclose(traj.T_W_B(20.0), traj.T_W_B(0.0), atol=1e-9)
    # ... and it actually went somewhere in between (around the ring).
    half = traj.T_W_B(11.0)
    assert np.linalg.norm(half[:3, 3] - traj.T_W_B(0.0)[:3, 3]) > 20.0


def test_static_start_holds_still_then_moves() -> None:
    traj = make_trajectory("handheld", 6.0, seed=1, static_start_s=2.0)
    still = traj.sample(np.linspace(0.0, 2.0, 50))
    assert np.abs(still.v_W).max() == 0.0 and np.abs(still.a_W).max() == 0.0 and np.abs(still.omega_B).max() == 0.0
    np.testing.assert_array_equal(still.R_W_B, np.repeat(still.R_W_B[:1], 50, axis=0))
    moving = traj.sample(np.linspace(3.5, 6.0, 50))
    assert np.linalg.norm(moving.v_W, axis=1).min() > 0.3


@pytest.mark.parametrize("style", ["handheld", "mav"])
def test_handheld_and_mav_excite_all_axes(style: str) -> None:
    m = make_trajectory(style, 20.0, seed=2).sample(np.linspace(0, 20, 4001))
    accel_rms = np.sqrt(np.mean((m.a_W - m.a_W.mean(0)) ** 2, axis=0))
    omega_rms = np.sqrt(np.mean(m.omega_B**2, axis=0))
    assert np.all(accel_rms > 0.3) and np.all(accel_rms < 3.0), accel_rms
    assert np.all(omega_rms > 0.1) and np.all(omega_rms < 2.0), omega_rms


def test_car_is_planar_with_gentle_tilt() -> None:
    m = make_trajectory("car", 20.0, seed=2).sample(np.linspace(0, 20, 2001))
    up_B = m.R_W_B[:, 2, :]  # world z in the body frame; body x is up in the EuRoC mount
    tilt_deg = np.degrees(np.arccos(np.clip(up_B[:, 0], -1, 1)))
    assert tilt_deg.max() < 5.0
    assert np.ptp(m.p_W[:, 2]) < 0.1
    assert np.linalg.norm(m.v_W, axis=1).mean() > 3.0


def test_seed_decides_the_trajectory() -> None:
    t = np.linspace(0, 5, 11)
    a, b, c = (make_trajectory("mav", 5.0, seed=s).sample(t).p_W for s in (7, 7, 8))
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0.1


def test_bad_arguments_raise_the_project_error() -> None:
    with pytest.raises(MdvioError, match="style"):
        make_trajectory("boat", 5.0, seed=0)
    with pytest.raises(MdvioError, match="loop"):
        make_trajectory("car", 1.2, seed=0, loop=True, static_start_s=0.5)

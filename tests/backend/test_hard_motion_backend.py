"""The smoother under hard motion, on simulated tracks: a camera that only turns (no parallax) keeps visual
factors and never resets; a still body learns its gyro bias; the frames without vision are counted."""

from __future__ import annotations

import numpy as np
import pytest

from mdvio.backend.estimator import NOMINAL_FOCAL_PX, VioEstimator
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0
from mdvio.datasets.synthetic.hard_motion import make_rotation_trajectory
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.tracks import TrackSimConfig, simulate_tracks
from mdvio.datasets.synthetic.world import make_world
from mdvio.eval.rotation_metrics import rotation_rmse_deg
from mdvio.tunables import replaced
from mdvio.types import FrameObservations, ImuBatch
from mdvio.vio.studies.backend_scenario import SYNTHETIC_CONFIG, run_frames, run_synthetic

# far points too: a camera turning in place sees the street's whole depth
TURNING_TRACKS = TrackSimConfig(max_tracks=140, max_depth_m=150.0)


def _turn_in_place(
    duration_s: float,
    seed: int,
    rotation_only_tracks: bool,
    blank_after_s: float | None = None,
    zero_rotation_sigma_rad: float = 0.0,
    stops: tuple[tuple[float, float], ...] = (),
    imu_model: dict | None = None,
):
    """The estimator after a rotation-only run (static start 1.5 s) and its rotation RMSE (deg); `imu_model`:
    overrides of the IMU noise model (`backend.imu`)."""
    traj = make_rotation_trajectory("rotation", duration_s, seed, EUROC_T_B_C0[:3, 3], static_start_s=1.5, stops=stops)
    imu = simulate_imu(traj, EUROC_IMU_NOISE, seed=seed)
    points = make_world("static", seed=seed).sample_static_points(20000, seed=seed)
    frames = simulate_tracks(traj.T_W_B, duration_s, EUROC_T_B_C0, points, seed=seed, config=TURNING_TRACKS)
    if blank_after_s is not None:  # no vision at all after this: the IMU and the stillness tests alone
        frames = [f if f.t_ns * 1e-9 < blank_after_s else f.subset(np.zeros(0, np.int64)) for f in frames]
    config = replaced(
        SYNTHETIC_CONFIG,
        vision={"rotation_only_tracks": rotation_only_tracks},
        stillness={"zero_rotation_sigma_rad": zero_rotation_sigma_rad},
        imu=imu_model or {},
    )
    est = VioEstimator(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE, config)
    est.add_imu(imu.imu)
    states, _ = run_frames(est, frames)
    t_s = np.array([s.t_ns for s in states]) * 1e-9
    R_est = np.stack([s.T_W_B[:3, :3] for s in states])
    return est, rotation_rmse_deg(traj.sample(t_s).R_W_B, R_est)


@pytest.mark.slow
def test_a_camera_turning_in_place_keeps_its_visual_factors_and_never_resets():
    on, rmse_on = _turn_in_place(20.0, 1, rotation_only_tracks=True)
    off, rmse_off = _turn_in_place(20.0, 1, rotation_only_tracks=False)
    rep_on, rep_off = on.report(), off.report()
    # without points at infinity, noise-made parallax triangulates garbage and the solve breaks
    assert rep_off.resets > 0
    assert rep_on.resets == 0, rep_on.failures
    assert rep_on.no_parallax_s > 15.0 and rep_off.no_parallax_s == 0.0
    assert on.book.n_landmarks > 50  # tracks at infinity outlive the window as far landmarks
    assert rmse_on < 0.1 < rmse_off


@pytest.mark.slow
def test_a_datasheet_gyro_keeps_vision_noise_out_of_a_turning_camera():
    # the IMU model inflates the datasheet 5x for vibration; `gyro_noise_scale: 0.2` gives the gyro its own back
    for seed in (1, 2):
        _, rmse_inflated = _turn_in_place(20.0, seed, True, imu_model={"imu_noise_scale": 5.0})
        datasheet = {"imu_noise_scale": 5.0, "gyro_noise_scale": 0.2}
        _, rmse_datasheet = _turn_in_place(20.0, seed, True, imu_model=datasheet)
        assert rmse_datasheet < 0.85 * rmse_inflated, seed


def test_zero_rotation_factors_teach_a_still_start_the_gyro_bias():
    # vision gone when the still start ends: the rotation is the gyro's, at the bias the still start left
    with_factors, rmse = _turn_in_place(8.0, 1, True, blank_after_s=1.6, zero_rotation_sigma_rad=5e-5)
    _, rmse_without = _turn_in_place(8.0, 1, True, blank_after_s=1.6)
    assert with_factors.report().resets == 0
    assert rmse < 0.08 < 0.2 < rmse_without  # the 0.5 s average of the static start alone leaves the bias off


def test_frames_without_vision_are_counted():
    run = run_synthetic(8.0, static_start_s=1.5, tracks=TrackSimConfig(max_tracks=50, blackouts_s=((4.0, 5.0),)))
    rep = run.est.report()
    assert rep.frames_without_vision == 20  # 1 s at 20 Hz
    assert rep.resets == 0
    assert rep.no_parallax_s < 1.0  # the hand-held walk has parallax (but for its slow first steps)


def test_a_still_camera_is_not_a_turning_one():
    # standing still, every track fits a point at infinity: the zero-velocity prior holds it, not the no-parallax
    # factors (their share would say nothing a still window does not)
    frames = [FrameObservations(k * 50_000_000, np.arange(30), np.zeros((30, 2)) + 0.01 * np.arange(30)[:, None])
              for k in range(60)]  # fmt: skip
    est = VioEstimator(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE, SYNTHETIC_CONFIG)
    t_ns = np.arange(0, 3_000_000_001, 5_000_000)
    gravity = np.tile([9.81, 0.0, 0.0], (len(t_ns), 1))  # EuRoC's body x is up
    rng = np.random.default_rng(2)
    est.add_imu(ImuBatch(t_ns, rng.normal(0.0, 1e-3, (len(t_ns), 3)), gravity + rng.normal(0.0, 1e-2, gravity.shape)))
    run_frames(est, frames)
    rep = est.report()
    assert rep.init_mode == "static" and rep.zero_velocity_keyframes > 10
    assert rep.no_parallax_s == 0.0


def test_a_turning_camera_that_stops_and_turns_again():
    # the no-parallax state is on when the stop comes: the still body's zero-velocity prior takes over, then the
    # camera turns again
    est, rmse = _turn_in_place(14.0, 2, True, stops=((6.0, 3.0),))
    rep = est.report()
    assert rep.resets == 0, rep.failures
    assert rep.zero_velocity_keyframes > 10 and rep.no_parallax_s > 4.0
    assert rmse < 0.1

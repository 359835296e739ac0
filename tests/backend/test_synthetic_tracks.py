"""The backend on simulated tracks of the synthetic world (real GTSAM, known truth): IMU integration, stillness,
starts, outliers, blackout. 20 s sequences with absolute ATE bounds; the 60 s acceptance is bench/bench_backend.py.
"""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from mdvio.backend.imu_preintegration import integrate, make_pim, preintegration_params
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.tracks import TrackSimConfig
from mdvio.tunables import replaced
from mdvio.types import ImuBatch
from mdvio.vio.studies.backend_scenario import (
    DEFAULT_TRACKS,
    FRONTEND_TRACKS,
    FULL_RATE_CONFIG,
    SYNTHETIC_CONFIG,
    run_synthetic,
)


def _preintegration_errors(imu: ImuBatch, traj, zero_order_hold: bool) -> tuple[float, float]:
    """Mean velocity (m/s) and rotation (rad) error of 0.1 s GTSAM predictions from the true state."""
    params = preintegration_params(EUROC_IMU_NOISE)

    def velocity(t: float) -> np.ndarray:
        return (traj.T_W_B(t + 1e-5)[:3, 3] - traj.T_W_B(t - 1e-5)[:3, 3]) / 2e-5

    dv, dr = [], []
    for t0 in np.arange(2.0, 8.0, 0.1):
        pim = make_pim(params, gtsam.imuBias.ConstantBias())
        if zero_order_hold:  # hold each sample over its interval: plain `integrateMeasurement` per sample
            i0, i1 = np.searchsorted(imu.t_ns, [round(t0 * 1e9), round((t0 + 0.1) * 1e9)])
            for i in range(i0, i1):
                pim.integrateMeasurement(imu.accel[i], imu.gyro[i], 1.0 / EUROC_IMU_NOISE.rate_hz)
        else:
            integrate(pim, imu, round(t0 * 1e9), round((t0 + 0.1) * 1e9))
        nav = pim.predict(gtsam.NavState(gtsam.Pose3(traj.T_W_B(t0)), velocity(t0)), gtsam.imuBias.ConstantBias())
        T1 = traj.T_W_B(t0 + 0.1)
        dv.append(np.linalg.norm(nav.velocity() - velocity(t0 + 0.1)))
        dr.append(np.linalg.norm(gtsam.Rot3(T1[:3, :3]).localCoordinates(nav.pose().rotation())))
    return float(np.mean(dv)), float(np.mean(dr))


def test_midpoint_preintegration_matches_the_true_motion():
    traj = make_trajectory("handheld", 8.0, seed=3)
    imu = simulate_imu(traj, EUROC_IMU_NOISE, seed=3, noise_free=True).imu
    dv, dr = _preintegration_errors(imu, traj, zero_order_hold=False)
    dv_zoh, dr_zoh = _preintegration_errors(imu, traj, zero_order_hold=True)
    assert dv < 2e-5 and dr < 1e-5  # exact samples: only the scheme's truncation error is left, far below IMU noise
    assert dv_zoh > 20 * dv and dr_zoh > 20 * dr  # holding samples is first order: far worse, not a near miss


def test_exact_measurements_give_an_exact_trajectory():
    exact = TrackSimConfig(pixel_noise_px=0.0, max_tracks=50)
    run = run_synthetic(8.0, static_start_s=1.0, tracks=exact, noise_free=True)
    rep = run.est.report()
    assert rep.init_mode == "static" and rep.resets == 0
    # exact data: the bound sits just under what holding each IMU sample gives, so it guards the midpoint scheme
    assert run.result["ate"]["rmse"] < 0.015


@pytest.mark.slow
def test_tracks_leaving_the_window_keep_their_information():
    # Near-exact data (0.01 px, exact IMU): shortening the factors of tracks whose oldest keyframe leaves the window
    # throws their information away and the window drifts; kept as landmarks, the lagged smoother matches a full
    # batch (bench/bench_backend_seeds.py --set vision.keep_leaving_tracks=false, or window.lag_s=70 for the batch,
    # compares them).
    exact = TrackSimConfig(pixel_noise_px=0.01, max_tracks=50)
    kept = run_synthetic(20.0, static_start_s=1.5, tracks=exact, noise_free=True)
    dropped = run_synthetic(
        20.0,
        static_start_s=1.5,
        tracks=exact,
        noise_free=True,
        config=replaced(SYNTHETIC_CONFIG, vision={"keep_leaving_tracks": False}),
    )
    assert kept.est.book.n_landmarks > 50
    assert kept.result["ate"]["rmse"] < 0.004
    assert dropped.result["ate"]["rmse"] > 4 * kept.result["ate"]["rmse"]


@pytest.fixture(scope="module")
def static_run():
    return run_synthetic(20.0, static_start_s=1.5)


def test_zero_velocity_only_while_still(static_run):
    # 1 px track noise gives a 1.7 px median flow when still: the flow test alone would fire while slowly moving
    # off, and a zero-velocity prior there costs real ATE; the IMU spread test keeps it to the still start.
    rep = static_run.est.report()
    assert rep.zero_velocity_keyframes >= 8
    assert max(static_run.est.zero_velocity_times_s) < 1.6  # the body starts moving at 1.5 s


def test_static_start_with_noisy_tracks(static_run):
    rep = static_run.est.report()
    assert rep.init_mode == "static" and rep.init_t_s == pytest.approx(0.5, abs=0.06)
    assert len(static_run.states) == len(static_run.frames) - 10  # every frame after the 0.5 s init window
    assert rep.resets == 0
    assert static_run.sim3_scale == pytest.approx(1.0, abs=0.01)  # a zero-velocity prior while moving pulls it off
    # the issue asks 0.05 m over 60 s (bench/bench_backend.py measures that); the bound here is about twice what
    # this 20 s run with the lean 50 tracks gives, so a regression trips it
    assert static_run.result["ate"]["rmse"] < 0.09


def test_smoothed_keyframes_beat_the_causal_poses(static_run):
    # Each keyframe as the window last saw it, after every track that saw it was in: it must beat the causal pose
    # (bench/bench_backend_seeds.py prints both over seeds).
    keyframes = [s.t_ns for s in static_run.states if s.is_keyframe]
    assert [s.t_ns for s in static_run.smoothed] == keyframes  # one each, in time order, the last window's too
    assert static_run.smoothed_result["ate"]["rmse"] < 0.9 * static_run.result["ate"]["rmse"]


@pytest.mark.slow
def test_outlier_observations_are_rejected():
    tracks = TrackSimConfig(max_tracks=50, outlier_fraction=0.05)
    run = run_synthetic(20.0, static_start_s=1.5, tracks=tracks)
    rep = run.est.report()
    n_obs = sum(len(f.track_ids) for f in run.frames) / 2  # ~ every second frame is a keyframe
    assert rep.outlier_observations > 0.5 * 0.05 * n_obs  # most injected outliers are caught
    assert rep.resets == 0
    # rejected outliers cost little: about twice this run's error
    # (bench/bench_backend_seeds.py --outliers 0.05 --tracks 50 --keyframes 10hz measures it over seeds)
    assert run.result["ate"]["rmse"] < 0.11


@pytest.mark.slow
def test_moving_start_by_visual_inertial_alignment():
    run = run_synthetic(20.0, tracks=DEFAULT_TRACKS)
    rep = run.est.report()
    assert rep.init_mode == "moving" and rep.init_t_s == pytest.approx(1.5, abs=0.06)
    assert rep.resets == 0
    # The scale and tilt come from the bundle-adjusted alignment of the first 1.5 s: a start that gets them wrong
    # spends the run paying for it (bench/bench_backend_seeds.py --starts moving --tracks 50 --keyframes 10hz).
    assert run.result["ate"]["rmse"] < 0.08
    assert run.smoothed_result["ate"]["rmse"] < 0.06  # smoothed keyframes saw every later track: tighter


@pytest.mark.slow
def test_moving_start_with_our_frontends_track_budget():
    # 140 tracks per frame, as our frontend gives on the synthetic streets: tighter bounds than the lean 50's above
    # (bench/bench_backend_seeds.py --starts moving --keyframes 10hz measures it over 60 s and seeds)
    run = run_synthetic(20.0, tracks=FRONTEND_TRACKS)
    rep = run.est.report()
    assert rep.init_mode == "moving" and rep.resets == 0
    assert run.result["ate"]["rmse"] < 0.04
    assert run.smoothed_result["ate"]["rmse"] < 0.03


@pytest.mark.slow
def test_every_frame_a_keyframe_uses_the_independent_noise_of_the_frames_between():
    # The simulated noise is independent frame to frame, so the frames between 10 Hz keyframes are information,
    # not redundancy (the acceptance benches' FULL_RATE_CONFIG; bench/bench_backend_seeds.py --keyframes 10hz
    # gives the other rate).
    full = run_synthetic(20.0, static_start_s=1.5, tracks=FRONTEND_TRACKS, config=FULL_RATE_CONFIG)
    tenth = run_synthetic(20.0, static_start_s=1.5, tracks=FRONTEND_TRACKS)
    rep = full.est.report()
    assert rep.resets == 0 and rep.keyframes > 1.9 * tenth.est.report().keyframes
    assert full.result["ate"]["rmse"] < 0.035
    assert full.result["ate"]["rmse"] < 0.7 * tenth.result["ate"]["rmse"]


@pytest.mark.slow
def test_stereo_gives_a_moving_start_its_scale():
    run = run_synthetic(20.0, tracks=DEFAULT_TRACKS, stereo=True)
    rep = run.est.report()
    assert rep.init_mode == "moving" and rep.resets == 0
    assert sum(np.isfinite(f.xy_right).all(axis=1).sum() for f in run.frames) > 0.5 * len(run.frames) * 50
    # the right camera's rays fix each new track's depth, hence the scale (bench/bench_backend.py's stereo cases)
    assert run.result["ate"]["rmse"] < 0.09
    assert abs(run.sim3_scale - 1.0) < 0.01


@pytest.mark.slow
def test_three_seconds_without_tracks_survive_on_imu():
    run = run_synthetic(20.0, static_start_s=1.5, tracks=TrackSimConfig(max_tracks=50, blackouts_s=((5.0, 8.0),)))
    rep = run.est.report()
    assert len(run.states) == len(run.frames) - 10  # poses straight through the blackout
    assert rep.resets == 0, rep.failures  # integration_sigma keeps the IMU-only stretch solvable
    assert run.est.book.n_factors > 20  # tracks are back in the graph after the blackout
    # 3 s of the 24 m on the IMU alone; bench/bench_backend.py's blackout_3s case measures it over 60 s
    assert run.result["ate"]["rmse"] < 0.15

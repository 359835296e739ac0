"""The backend on simulated tracks of the synthetic world (real GTSAM, known truth): IMU integration, stillness,
starts, outliers, blackout. 20 s sequences with absolute ATE bounds; the 60 s acceptance is bench/bench_backend.py.
"""

from __future__ import annotations

from dataclasses import replace

import gtsam
import numpy as np
import pytest
from mdvio.backend.imu_preintegration import integrate, make_pim, preintegration_params
from mdvio.backend.scenario import DEFAULT_TRACKS, FRONTEND_TRACKS, FULL_RATE_CONFIG, SYNTHETIC_CONFIG, run_synthetic
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.tracks import TrackSimConfig

from mdvio.types import ImuBatch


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
    assert dv < 2e-5 and dr < 1e-5  # 6e-6 m/s, 1.5e-6 rad measured per 0.1 s
    assert dv_zoh > 20 * dv and dr_zoh > 20 * dr  # holding samples: 1.4e-3 m/s, 5e-4 rad


def test_exact_measurements_give_an_exact_trajectory():
    exact = TrackSimConfig(pixel_noise_px=0.0, max_tracks=50)
    run = run_synthetic(8.0, static_start_s=1.0, tracks=exact, noise_free=True)
    rep = run.est.report()
    assert rep["init_mode"] == "static" and rep["resets"] == 0
    assert run.result["ate"]["rmse"] < 0.015  # 0.005 m measured over 7.6 m (0.016 m before the midpoint fix)


def test_tracks_leaving_the_window_keep_their_information():
    # Near-exact data (0.01 px, exact IMU): shortening the factors of tracks whose oldest keyframe leaves the
    # window threw their information away and the window drifted (0.023 m measured); kept as landmarks, the
    # lagged smoother matches a full batch (0.0016 m measured, 0.0018 m with no marginalisation at all).
    exact = TrackSimConfig(pixel_noise_px=0.01, max_tracks=50)
    kept = run_synthetic(20.0, static_start_s=1.5, tracks=exact, noise_free=True)
    dropped = run_synthetic(
        20.0,
        static_start_s=1.5,
        tracks=exact,
        noise_free=True,
        config=replace(SYNTHETIC_CONFIG, keep_leaving_tracks=False),
    )
    assert kept.est.book.n_landmarks > 50
    assert kept.result["ate"]["rmse"] < 0.004
    assert dropped.result["ate"]["rmse"] > 4 * kept.result["ate"]["rmse"]


@pytest.fixture(scope="module")
def static_run():
    return run_synthetic(20.0, static_start_s=1.5)


def test_zero_velocity_only_while_still(static_run):
    # 1 px track noise gives a 1.7 px median flow when still: the flow test alone fired while slowly moving
    # off (a single such prior cost 0.1 m ATE on exact data); the IMU spread test keeps it to the still start.
    rep = static_run.est.report()
    assert rep["zero_velocity_keyframes"] >= 8
    assert max(static_run.est.zero_velocity_times_s) < 1.6  # the body starts moving at 1.5 s


def test_static_start_with_noisy_tracks(static_run):
    rep = static_run.est.report()
    assert rep["init_mode"] == "static" and rep["init_t_s"] == pytest.approx(0.5, abs=0.06)
    assert len(static_run.states) == len(static_run.frames) - 10  # every frame after the 0.5 s init window
    assert rep["resets"] == 0
    assert static_run.sim3_scale == pytest.approx(1.0, abs=0.01)  # was 2 % off before the stillness fix
    # 0.047 m measured over 24 m (0.051 m with leaving tracks frozen into linearisations, 0.126 m with them
    # shortened); the issue asks 0.05 m over 60 s
    assert static_run.result["ate"]["rmse"] < 0.09


def test_smoothed_keyframes_beat_the_causal_poses(static_run):
    # Each keyframe as the window last saw it, after every track that saw it was in: 0.035 m measured against the
    # causal 0.047 m (60 s, 50 tracks, seeds 1-5: 0.092 vs 0.103 m mean; moving starts 0.066 vs 0.075 m).
    keyframes = [s.t_ns for s in static_run.states if s.is_keyframe]
    assert [s.t_ns for s in static_run.smoothed] == keyframes  # one each, in time order, the last window's too
    assert static_run.smoothed_result["ate"]["rmse"] < 0.9 * static_run.result["ate"]["rmse"]


def test_outlier_observations_are_rejected():
    tracks = TrackSimConfig(max_tracks=50, outlier_fraction=0.05)
    run = run_synthetic(20.0, static_start_s=1.5, tracks=tracks)
    rep = run.est.report()
    n_obs = sum(len(f.track_ids) for f in run.frames) / 2  # ~ every second frame is a keyframe
    assert rep["outlier_observations"] > 0.5 * 0.05 * n_obs  # most injected outliers are caught
    assert rep["resets"] == 0
    assert run.result["ate"]["rmse"] < 0.11  # 0.052 m measured over 24 m (clean: 0.047; 0.114 before tracks were kept)


def test_moving_start_by_visual_inertial_alignment():
    run = run_synthetic(20.0, tracks=DEFAULT_TRACKS)
    rep = run.est.report()
    assert rep["init_mode"] == "moving" and rep["init_t_s"] == pytest.approx(1.5, abs=0.06)
    assert rep["resets"] == 0
    # 0.058 m measured over 27 m (0.087 m with leaving tracks frozen into linearisations, not landmarks). 0.20 m
    # while the alignment took its scale from neighbour-pair differences of
    # unadjusted PnP poses (25-60x too small, most of the error in the first 2 s); 0.50 m before the smoother
    # bundle-adjusted the start and the prior let its 3 deg tilt loose.
    assert run.result["ate"]["rmse"] < 0.08
    assert run.smoothed_result["ate"]["rmse"] < 0.06  # smoothed keyframes: 0.044 m measured


def test_moving_start_with_our_frontends_track_budget():
    # 140 tracks per frame, as our frontend gives on the synthetic streets (the lean 50: 0.058 m above):
    # 0.025 m measured over 27 m, smoothed keyframes 0.015 m, 33 ms per keyframe
    run = run_synthetic(20.0, tracks=FRONTEND_TRACKS)
    rep = run.est.report()
    assert rep["init_mode"] == "moving" and rep["resets"] == 0
    assert run.result["ate"]["rmse"] < 0.04
    assert run.smoothed_result["ate"]["rmse"] < 0.03


def test_every_frame_a_keyframe_uses_the_independent_noise_of_the_frames_between():
    # The simulated noise is independent frame to frame, so the frames between 10 Hz keyframes are information,
    # not redundancy (the acceptance benches' FULL_RATE_CONFIG). Static start, 140 tracks: 0.025 m measured at
    # 20 Hz, 0.051 m at 10 Hz.
    full = run_synthetic(20.0, static_start_s=1.5, tracks=FRONTEND_TRACKS, config=FULL_RATE_CONFIG)
    tenth = run_synthetic(20.0, static_start_s=1.5, tracks=FRONTEND_TRACKS)
    rep = full.est.report()
    assert rep["resets"] == 0 and rep["keyframes"] > 1.9 * tenth.est.report()["keyframes"]
    assert full.result["ate"]["rmse"] < 0.035
    assert full.result["ate"]["rmse"] < 0.7 * tenth.result["ate"]["rmse"]


def test_stereo_gives_a_moving_start_its_scale():
    run = run_synthetic(20.0, tracks=DEFAULT_TRACKS, stereo=True)
    rep = run.est.report()
    assert rep["init_mode"] == "moving" and rep["resets"] == 0
    assert sum(np.isfinite(f.xy_right).all(axis=1).sum() for f in run.frames) > 0.5 * len(run.frames) * 50
    # 0.047 m measured (mono: 0.20 m): the right camera's rays fix each new track's depth, hence the scale
    assert run.result["ate"]["rmse"] < 0.09
    assert abs(run.sim3_scale - 1.0) < 0.01


def test_three_seconds_without_tracks_survive_on_imu():
    run = run_synthetic(20.0, static_start_s=1.5, tracks=TrackSimConfig(max_tracks=50, blackouts_s=((5.0, 8.0),)))
    rep = run.est.report()
    assert len(run.states) == len(run.frames) - 10  # poses straight through the blackout
    assert rep["resets"] == 0, rep["failures"]  # one IndeterminantLinearSystem reset before integration_sigma
    assert run.est.book.n_factors > 20  # tracks are back in the graph after the blackout
    assert run.result["ate"]["rmse"] < 0.15  # 0.063 m measured over 24 m, 3 s of it IMU only (0.184 m before)

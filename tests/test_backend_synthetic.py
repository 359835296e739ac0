"""The backend on simulated tracks of the synthetic street (real GTSAM, known truth): starts, outliers, blackout."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from backend.config import BackendConfig
from backend.estimator import VioEstimator
from calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0
from datasets.synthetic.imu_sim import simulate_imu
from datasets.synthetic.motion import make_trajectory
from datasets.synthetic.tracks import TrackSimConfig, simulate_tracks
from datasets.synthetic.world import make_world
from eval.evaluate import evaluate
from eval.trajectory import Trajectory

# The simulation's noise is known exactly, so the backend is told it: 1 px tracks, datasheet IMU (x2).
SYN_CONFIG = BackendConfig(pixel_sigma_px=1.0, imu_noise_scale=2.0, outlier_threshold_px=4.0, zero_velocity_flow_px=1.9)


DEFAULT_TRACKS = TrackSimConfig(max_tracks=50)


def _run(duration_s, static_start_s=0.0, tracks=DEFAULT_TRACKS, noise_free=False, config=SYN_CONFIG):
    traj = make_trajectory("handheld", duration_s, seed=3, static_start_s=static_start_s)
    imu = simulate_imu(traj, EUROC_IMU_NOISE, seed=3, noise_free=noise_free)
    points = make_world("static", seed=3).sample_static_points(20000, seed=3)
    frames = simulate_tracks(traj.T_W_B, duration_s, EUROC_T_B_C0, points, seed=3, config=tracks)
    est = VioEstimator(EUROC_T_B_C0, EUROC_IMU_NOISE, config)
    est.add_imu(imu.imu)
    states = [s for f in frames for s in est.add_frame(f)]
    t_s = np.array([s.t_ns for s in states]) * 1e-9
    gt_t = np.arange(0.0, duration_s + 1e-9, 0.05)
    gt = Trajectory.from_T(gt_t, np.stack([traj.T_W_B(t) for t in gt_t]))
    result = evaluate(gt, Trajectory.from_T(t_s, np.stack([s.T_W_B for s in states])), align="se3")
    return est, frames, states, result


def test_exact_measurements_give_an_exact_trajectory():
    est, _, _, res = _run(
        8.0,
        static_start_s=1.0,
        tracks=TrackSimConfig(pixel_noise_px=0.0, max_tracks=50),
        noise_free=True,
        config=replace(SYN_CONFIG, zero_velocity_flow_px=0.3),
    )
    assert est.report()["init_mode"] == "static"
    assert res["ate"]["rmse"] < 0.05  # 0.016 m measured over 8 m; IMU integration is the only error left


def test_static_start_with_noisy_tracks():
    est, frames, states, res = _run(12.0, static_start_s=1.5)
    rep = est.report()
    assert rep["init_mode"] == "static" and rep["init_t_s"] == pytest.approx(0.5, abs=0.06)
    assert len(states) == len(frames) - 10  # every frame after the 0.5 s init window has a pose
    assert rep["zero_velocity_keyframes"] >= 5 and rep["resets"] == 0
    assert res["ate"]["rmse"] < 0.02 * res["path_length_m"]  # < 2 % of the path (1.5 % measured)


def test_moving_start_by_visual_inertial_alignment():
    est, _, _, res = _run(12.0)
    rep = est.report()
    assert rep["init_mode"] == "moving" and rep["init_t_s"] < 4.0
    assert res["scale"] == 1.0 and rep["resets"] == 0
    assert res["ate"]["rmse"] < 0.04 * res["path_length_m"]


def test_outlier_observations_are_rejected():
    tracks = TrackSimConfig(max_tracks=50, outlier_fraction=0.05)
    est, frames, _, res = _run(12.0, static_start_s=1.5, tracks=tracks)
    rep = est.report()
    n_obs = sum(len(f.track_ids) for f in frames) / 2  # ~ every second frame is a keyframe
    assert rep["outlier_observations"] > 0.5 * 0.05 * n_obs  # most injected outliers are caught
    assert rep["resets"] == 0
    assert res["ate"]["rmse"] < 0.03 * res["path_length_m"]


def test_three_seconds_without_tracks_survive_on_imu():
    tracks = TrackSimConfig(max_tracks=50, blackouts_s=((5.0, 8.0),))
    est, frames, states, res = _run(12.0, static_start_s=1.5, tracks=tracks)
    rep = est.report()
    assert len(states) == len(frames) - 10  # poses straight through the blackout
    # When tracks return, the smoother may fail once (logged) and restart from the IMU-propagated state.
    assert rep["resets"] <= 1 and all(e["t_s"] >= 5.0 for e in rep["failures"])
    assert est.book.n_factors > 20  # tracks are back in the graph after the blackout
    # 3 s of IMU-only dead reckoning costs ~0.8 m here (6.5 % of the path); bound it, then vision takes over.
    assert res["ate"]["rmse"] < 0.10 * res["path_length_m"]

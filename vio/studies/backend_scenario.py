"""Simulated-track scenarios for the backend (shared by tests and `bench/bench_backend.py`).

One scenario: the synthetic hand-held trajectory, its IMU (EuRoC datasheet noise), feature tracks of the static
world's points, the backend run over all of it, and the ATE (se3) against the true trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mdvio.backend.config import BackendConfig, ImuConfig, StillnessConfig, VisionConfig
from mdvio.backend.estimator import NOMINAL_FOCAL_PX, VioEstimator
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0, EUROC_T_B_C1
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.tracks import TrackSimConfig, simulate_tracks
from mdvio.datasets.synthetic.world import make_world
from mdvio.eval.evaluate import evaluate
from mdvio.eval.trajectory import Trajectory
from mdvio.tunables import replaced
from mdvio.types import FrameObservations, StateEstimate

# The simulation's noise is known exactly: 1 px per axis on every observation (also frame to frame, unlike a
# KLT tracker's sub-pixel jitter) and the IMU datasheet densities (no motor vibration), so the backend is told so.
# Independent per-frame noise inflates a track's apparent parallax, so keeping only high-parallax tracks at the
# window edge selects noise and biases the scale: hence a low `keep_min_parallax_px` (`bench/bench_backend_seeds.py`).
SYNTHETIC_CONFIG = BackendConfig(
    vision=VisionConfig(
        pixel_sigma_px=1.0,
        keep_min_parallax_px=10.0,
        # its observations carry the modelled noise (chi2 ~ 2 each): no settling test
        keep_max_chi2_per_obs=float("inf"),
    ),
    imu=ImuConfig(imu_noise_scale=1.0),
    stillness=StillnessConfig(track_jitter_px=1.0, zero_velocity_imu_sigmas=2.5),
)
# Every camera frame a keyframe (20 Hz), for the acceptance runs (bench/). The simulated noise is independent frame
# to frame, so the frames between 10 Hz keyframes are information, not redundancy: dropping them, not the window,
# is what limits the 10 Hz runs. A track then spans twice the keyframes, so a smart factor keeps up to 50; the
# shorter lag (32 keyframes) costs no accuracy and less time. Real tracks differ (a KLT track's error is correlated
# frame to frame), so `BackendConfig` keeps 10 Hz keyframes. `bench/bench_backend_seeds.py --keyframes
# every-frame|10hz [--set window.lag_s=70]` and `bench/bench_backend.py` (the eqvio file) measure both.
FULL_RATE_CONFIG = replaced(
    SYNTHETIC_CONFIG, window={"keyframe_interval_s": 0.05, "lag_s": 1.6}, vision={"max_track_keyframes": 50}
)
KEYFRAME_RATES = {"every-frame": FULL_RATE_CONFIG, "10hz": SYNTHETIC_CONFIG}  # the benches' `--keyframes`
# The tests' lean frontend (fast to run). The acceptance runs (bench/) simulate our own frontend's budget instead:
# the tracks per frame and track lengths `vio run` reports (report.json `frontend`) on bench/bench_pipeline_seeds.py's
# dynamic street. The count matters, even with nothing marginalised (`bench/bench_backend_seeds.py --tracks 50`).
DEFAULT_TRACKS = TrackSimConfig(max_tracks=50)
FRONTEND_TRACKS = TrackSimConfig(max_tracks=140)


@dataclass
class ScenarioResult:
    """The estimator after the run, its inputs and outputs, and the evaluation summary (`evaluate`'s dict)."""

    est: VioEstimator
    frames: list[FrameObservations]
    states: list[StateEstimate]
    result: dict
    sim3_scale: float
    smoothed: list[StateEstimate]  # each keyframe's fixed-lag smoothed estimate (`VioEstimator.pop_smoothed`)
    smoothed_result: dict  # `evaluate`'s dict for them (se3)
    sim3_ate_m: float  # ATE RMSE of the causal poses after a sim3 alignment: what is left once scale is forgiven


def run_synthetic(
    duration_s: float,
    static_start_s: float = 0.0,
    tracks: TrackSimConfig = DEFAULT_TRACKS,
    noise_free: bool = False,
    config: BackendConfig = SYNTHETIC_CONFIG,
    seed: int = 3,
    stereo: bool = False,
) -> ScenarioResult:
    """Run the backend on one simulated hand-held sequence of `duration_s` seconds and score it (se3 ATE).

    `stereo`: tracks are also seen by EuRoC's right camera, and the backend is told about it."""
    traj = make_trajectory("handheld", duration_s, seed=seed, static_start_s=static_start_s)
    imu = simulate_imu(traj, EUROC_IMU_NOISE, seed=seed, noise_free=noise_free)
    points = make_world("static", seed=seed).sample_static_points(20000, seed=seed)
    T_B_C1 = EUROC_T_B_C1 if stereo else None
    frames = simulate_tracks(traj.T_W_B, duration_s, EUROC_T_B_C0, points, seed=seed, config=tracks, T_B_C1=T_B_C1)
    est = VioEstimator(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE, config, T_B_C1=T_B_C1)
    est.add_imu(imu.imu)
    states, smoothed = run_frames(est, frames)
    gt_t = np.arange(0.0, duration_s + 1e-9, 0.05)
    gt = Trajectory.from_T(gt_t, np.stack([traj.T_W_B(t) for t in gt_t]))
    out = states_trajectory(states)
    result = evaluate(gt, out, align="se3")
    sim3 = evaluate(gt, out, align="sim3")
    smoothed_result = evaluate(gt, states_trajectory(smoothed), align="se3")
    return ScenarioResult(
        est, frames, states, result, float(sim3["scale"]), smoothed, smoothed_result, sim3["ate"]["rmse"]
    )


def run_frames(est: VioEstimator, frames: list[FrameObservations]) -> tuple[list[StateEstimate], list[StateEstimate]]:
    """Feed `frames` to `est` (its IMU already added): the causal states, and every keyframe's smoothed one."""
    states, smoothed = [], []
    for frame in frames:
        states += est.add_frame(frame)
        smoothed += est.pop_smoothed()
    return states, smoothed + est.finish()


def states_trajectory(states: list[StateEstimate]) -> Trajectory:
    """The poses of `states` as a `Trajectory` (seconds)."""
    return Trajectory.from_T(np.array([s.t_ns for s in states]) * 1e-9, np.stack([s.T_W_B for s in states]))

"""Recovery from a diverged state: detect it once, re-initialise, and carry on from the last trusted pose."""

import numpy as np
import pytest

from mdvio.backend.config import BackendConfig
from mdvio.backend.estimator import NOMINAL_FOCAL_PX, VioEstimator
from mdvio.backend.initialization import WARN_EVERY_ATTEMPTS
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.tracks import TrackSimConfig, simulate_tracks
from mdvio.datasets.synthetic.world import make_world
from mdvio.errors import InvalidValueError
from mdvio.tunables import replaced
from mdvio.vio.studies.backend_scenario import DEFAULT_TRACKS, SYNTHETIC_CONFIG, run_frames


def _moving_walk(
    duration: float, config: BackendConfig, tracks: TrackSimConfig = DEFAULT_TRACKS
) -> tuple[VioEstimator, list]:
    """An estimator with `config` fed the IMU of a hand-held walk that starts moving, and the walk's tracks."""
    traj = make_trajectory("handheld", duration, seed=3)
    sim = simulate_imu(traj, EUROC_IMU_NOISE, seed=3)
    points = make_world("static", seed=3).sample_static_points(20000, seed=3)
    frames = simulate_tracks(traj.T_W_B, duration, EUROC_T_B_C0, points, seed=3, config=tracks)
    est = VioEstimator(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE, config)
    est.add_imu(sim.imu)
    return est, frames


def test_accelerometer_knock_reinitialises_once_and_recovers():
    duration = 14.0
    traj = make_trajectory("handheld", duration, seed=3, static_start_s=1.0)
    sim = simulate_imu(traj, EUROC_IMU_NOISE, seed=3)
    t_s = sim.imu.t_ns * 1e-9
    sim.imu.accel[(t_s > 6.0) & (t_s < 6.6)] += [0.0, 60.0, 0.0]  # a knock: 0.6 s of nonsense acceleration
    points = make_world("static", seed=3).sample_static_points(20000, seed=3)
    frames = simulate_tracks(traj.T_W_B, duration, EUROC_T_B_C0, points, seed=3, config=DEFAULT_TRACKS)
    est = VioEstimator(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE, SYNTHETIC_CONFIG)
    est.add_imu(sim.imu)
    states, smoothed = run_frames(est, frames)

    failures = est.report().failures
    assert [f.action for f in failures] == ["reinitialize"]  # once, not a spiral of restarts
    assert 6.0 < failures[0].t_s < 7.5
    t_state = np.array([s.t_ns for s in states]) * 1e-9
    assert t_state[-1] > duration - 0.2  # poses go on to the end
    T_align = traj.T_W_B(t_state[0]) @ np.linalg.inv(states[0].T_W_B)
    est_p = np.stack([(T_align @ s.T_W_B)[:3, 3] for s in states])
    err = np.linalg.norm(est_p - np.stack([traj.T_W_B(t)[:3, 3] for t in t_state]), axis=1)
    assert err[t_state < 6.0].max() < 0.3  # fine before the knock
    after = err[t_state > 8.0]
    # The offset the knock caused is kept (the anchor is the last pose before detection), but it stops growing.
    assert after.max() - after.min() < 2.0
    # The diverged window's keyframes get no smoothed pose (their estimates are what diverged); all others do.
    t_smoothed = np.array([s.t_ns for s in smoothed]) * 1e-9
    assert set(t_smoothed) <= set(t_state[[s.is_keyframe for s in states]])
    lost = (t_smoothed > failures[0].t_s - SYNTHETIC_CONFIG.window.lag_s + 0.2) & (t_smoothed <= failures[0].t_s)
    assert not lost.any() and t_smoothed[-1] > duration - 0.2


def test_a_start_the_solver_rejects_is_a_logged_failure_not_a_crash():
    # A 3 m/s velocity prior next to the datasheet-tight IMU leaves GTSAM's Cholesky short of rank in the very
    # first update (priors and IMU factors only); that must come back as a logged failure, not raise out of `add_frame`.
    est, frames = _moving_walk(4.0, replaced(SYNTHETIC_CONFIG, priors={"init_velocity_sigma_mps": 3.0}))
    for f in frames:
        est.add_frame(f)

    failures = est.report().failures
    assert failures and all(f.kind == "solver" and f.action == "reinitialize" for f in failures)
    assert failures[0].detail.startswith("start: ")
    assert not est.initialized and est.report().init_mode is None  # no start was made, so none is reported


def test_a_start_that_cannot_succeed_is_said_not_silent(caplog):
    # A frontend that delivers 10 tracks per frame: the alignment's two-view structure needs 15 shared ones, so
    # no moving start can ever succeed (one try per frame from 1.5 s on: 150 tries in 9 s).
    est, frames = _moving_walk(9.0, SYNTHETIC_CONFIG, TrackSimConfig(max_tracks=10))
    with caplog.at_level("WARNING", logger="mdvio.backend.initialization"):
        states = [s for f in frames for s in est.add_frame(f)]
    assert states == [] and est.report().init_attempts_moving >= WARN_EVERY_ATTEMPTS
    said = [r.getMessage() for r in caplog.records if "no start yet" in r.getMessage()]
    assert len(said) == est.report().init_attempts_moving // WARN_EVERY_ATTEMPTS
    assert "1.5 s window share" in said[0] and "(15 needed" in said[0]


def test_an_alignment_window_longer_than_the_sliding_window_is_refused():
    # Its keyframes would leave the smoother in the very update that starts it (GTSAM raises a KeyError on x0).
    refused = r"init_window_s \(3.0 s\) must be shorter than window.lag_s \(2.5 s\)"
    with pytest.raises(InvalidValueError, match=refused):
        replaced(SYNTHETIC_CONFIG, moving_start={"init_window_s": 3.0})
    longer = replaced(SYNTHETIC_CONFIG, moving_start={"init_window_s": 3.0}, window={"lag_s": 4.0})
    assert longer.moving_start.init_window_s == 3.0


class _FailsNextUpdate:
    """The real smoother, except that its next update raises as GTSAM does on a rank-deficient system."""

    def __init__(self, smoother) -> None:
        self._smoother = smoother

    def update(self, *args) -> None:
        raise RuntimeError("Indeterminant linear system detected while working near variable x42")

    def __getattr__(self, name: str):
        return getattr(self._smoother, name)


def test_a_solver_failure_resets_from_the_last_good_state():
    traj = make_trajectory("handheld", 8.0, seed=3)
    est, frames = _moving_walk(8.0, SYNTHETIC_CONFIG)
    states, smoothed = [], []
    for i, frame in enumerate(frames):
        if i == 80:  # 4 s: the next keyframe's update fails
            est.smoother = _FailsNextUpdate(est.smoother)
        states += est.add_frame(frame)
        smoothed += est.pop_smoothed()
    smoothed += est.finish()

    failures = est.report().failures
    assert [(f.kind, f.action) for f in failures] == [("solver", "reset")]
    assert failures[0].t_s == pytest.approx(4.0, abs=0.15) and "Indeterminant" in failures[0].detail
    t_state = np.array([s.t_ns for s in states]) * 1e-9
    after_start = {f.t_ns for f in frames if f.t_ns * 1e-9 >= est.report().init_t_s}
    assert after_start <= {s.t_ns for s in states}  # a pose for every frame, the failed keyframe's too
    T_align = traj.T_W_B(t_state[0]) @ np.linalg.inv(states[0].T_W_B)
    err = [np.linalg.norm((T_align @ s.T_W_B)[:3, 3] - traj.T_W_B(s.t_ns * 1e-9)[:3, 3]) for s in states]
    # went on from the last good state: the error stays what this walk gives without the failure (first-pose aligned)
    assert max(err) < 0.3
    # The window the failure cut short is written smoothed from its last good estimate: no keyframe is missing.
    assert [s.t_ns for s in smoothed] == [s.t_ns for s in states if s.is_keyframe]


def test_finishing_before_initialization_gives_no_keyframes_and_no_error():
    # a run shorter than the start needs (e.g. `--max-frames 8`) ends with an estimator that never started
    est = VioEstimator(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE)
    assert not est.initialized
    assert est.finish() == []
    assert est.report().keyframes == 0

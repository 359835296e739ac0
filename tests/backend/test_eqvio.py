"""The whole backend on GTSAM's real eqvio file (30 s of EuRoC V1_01), scored against V1_01 ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from mdvio.backend.estimator import NOMINAL_FOCAL_PX, VioEstimator
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE
from mdvio.datasets.track_file import bundled_eqvio_path, read_track_file
from mdvio.eval.evaluate import evaluate
from mdvio.eval.trajectory import Trajectory
from mdvio.eval.trajectory_io import read_trajectory
from tests.helpers import shared_path


def _eqvio_estimator():
    """The eqvio file's tracks and an estimator with its IMU (skips when the gtsam wheel lacks the file)."""
    path = bundled_eqvio_path()
    if not path.exists():
        pytest.skip(f"gtsam wheel has no {path}")
    tracks = read_track_file(path)
    est = VioEstimator(tracks.T_B_C, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE)
    est.add_imu(tracks.imu)
    return tracks, est


@pytest.fixture(scope="module")
def run():
    tracks, est = _eqvio_estimator()
    states = [s for f in tracks.frames for s in est.add_frame(f)]
    return tracks, est, states


def test_eqvio_runs_without_reset_and_outputs_every_frame(run):
    tracks, est, states = run
    rep = est.report()
    assert rep.resets == 0, rep.failures
    assert rep.init_mode == "static"  # the MAV stands still for 5 s
    first = next(i for i, f in enumerate(tracks.frames) if f.t_ns == states[0].t_ns)
    assert len(states) == len(tracks.frames) - first
    assert rep.zero_velocity_keyframes >= 10  # the still start is detected from image flow, not only assumed
    assert 200 <= rep.keyframes <= 400  # ~10 Hz over 30 s


def test_eqvio_ate_against_v101_ground_truth(run):
    _, _, states = run
    gt = read_trajectory(shared_path("acceptance", "euroc_v101_gt.txt"))
    est = Trajectory.from_T(np.array([s.t_ns for s in states]) * 1e-9, np.stack([s.T_W_B for s in states]))
    se3 = evaluate(gt, est, align="se3")
    sim3 = evaluate(gt, est, align="sim3")
    assert se3["pairs"] > 500
    # the goal, well inside the 0.10 m target: about twice what the file gives, so a regression trips it
    # (bench/bench_backend.py --quick measures it)
    assert se3["ate"]["rmse"] < 0.04
    assert sim3["scale"] == pytest.approx(1.0, abs=0.1)  # metric scale comes from the IMU


def test_eqvio_gyro_bias_matches_the_still_start(run):
    tracks, _, states = run
    # While the MAV stands still (first 4 s), the mean gyro rate is the gyro bias.
    still = tracks.imu.between(tracks.imu.t_ns[0], tracks.imu.t_ns[0] + int(4e9))
    bg = np.stack([s.bias_gyro for s in states])
    np.testing.assert_allclose(bg[-1], still.gyro.mean(axis=0), atol=0.01)
    assert np.abs(np.stack([s.bias_accel for s in states])).max() < 0.5  # m/s^2


@pytest.mark.slow
@pytest.mark.parametrize("skip_s", [9.0, 12.0])
def test_eqvio_started_in_flight_is_a_moving_start_on_real_data(skip_s):
    # The file from `skip_s` on: the MAV is flying, with EuRoC's real gyro bias (0.077 rad/s about z, 15 times the
    # 5 mrad/s prior), which the synthetic IMU (5 mrad/s biases) never shows: a moving start that holds the camera to
    # the gyro at zero bias passes the synthetic tests and diverges here, so this is the real check.
    path = bundled_eqvio_path()
    if not path.exists():
        pytest.skip(f"gtsam wheel has no {path}")
    tracks = read_track_file(path)
    t0 = tracks.frames[0].t_ns + int(skip_s * 1e9)
    keep = tracks.imu.t_ns >= t0 - int(0.05e9)
    est = VioEstimator(tracks.T_B_C, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE)
    est.add_imu(type(tracks.imu)(tracks.imu.t_ns[keep], tracks.imu.gyro[keep], tracks.imu.accel[keep]))
    states = [s for f in tracks.frames if f.t_ns >= t0 for s in est.add_frame(f)]
    rep = est.report()
    assert rep.init_mode == "moving" and rep.init_t_s < 4.0 and rep.resets == 0, rep.failures
    gt = read_trajectory(shared_path("acceptance", "euroc_v101_gt.txt"))
    traj = Trajectory.from_T(np.array([s.t_ns for s in states]) * 1e-9, np.stack([s.T_W_B for s in states]))
    se3 = evaluate(gt, traj, align="se3")
    assert se3["path_length_m"] > 5.0
    assert se3["ate"]["rmse"] < 0.10  # the target for the whole file
    assert evaluate(gt, traj, align="sim3")["scale"] == pytest.approx(1.0, abs=0.05)


def test_backfilled_observations_join_their_tracks_at_their_keyframes():
    """A track whose class came two frames late hands its earlier observations over as `backfill`: the ones of
    frames that became keyframes join its record there."""
    tracks, est = _eqvio_estimator()
    frames = tracks.frames[:203]
    for f in frames[:200]:
        est.add_frame(f)
    assert est.initialized
    late = 10**9  # a new id observing what an existing track sees: consistent geometry
    source = int(np.intersect1d(frames[200].track_ids, frames[202].track_ids)[0])
    seen = [f.xy[f.track_ids == source][0] for f in frames[200:203]]
    est.add_frame(frames[200])
    est.add_frame(frames[201])
    last = frames[202]
    last.track_ids, last.xy = np.append(last.track_ids, late), np.vstack([last.xy, seen[2]])
    last.backfill = (np.array([2, 1]), np.array([late, late]), np.array(seen[:2]))
    keyframes = list(est.recent_keyframes)[-2:]  # what frames 200 and 201 became
    est.add_frame(last)
    assert any(k is not None for k in keyframes)  # ~10 Hz keyframes at 20 Hz: one of two frames is one
    record = est.book.tracks[late]
    for k, xy in zip(keyframes, seen[:2], strict=True):
        if k is not None:
            np.testing.assert_array_equal(record.obs[k], xy)

"""Stillness: static-start detection (a still IMU is not enough when the image says the body moves), and the
stops after motion that the window holds."""

import gtsam
import numpy as np
from gtsam.symbol_shorthand import X

from mdvio.backend.config import HealthConfig, PriorConfig, StillnessConfig
from mdvio.backend.estimator import NOMINAL_FOCAL_PX
from mdvio.backend.initialization import is_static
from mdvio.backend.stillness import StillnessDetector
from mdvio.backend.window_priors import WindowPriors
from mdvio.types import FrameObservations, ImuBatch


def _still_imu(rng: np.random.Generator, n: int = 100) -> ImuBatch:
    t_ns = np.arange(n, dtype=np.int64) * 5_000_000
    gyro = rng.normal(0.0, 1e-3, (n, 3))
    accel = np.array([9.81, 0.0, 0.0]) + rng.normal(0.0, 1e-2, (n, 3))
    return ImuBatch(t_ns, gyro, accel)


def _frame(t_ns: int, ids: np.ndarray, xy: np.ndarray) -> FrameObservations:
    return FrameObservations(t_ns, ids, xy)


def test_constant_velocity_with_lost_tracks_is_not_static(rng):
    # A car cruising: the IMU reads like rest, and every track of the first frame is gone by the last one.
    imu, cfg = _still_imu(rng), StillnessConfig()
    xy = rng.uniform(-0.5, 0.5, (50, 2))
    first, last = _frame(0, np.arange(50), xy), _frame(500_000_000, np.arange(50, 100), xy)
    assert not is_static(imu, first, last, cfg, NOMINAL_FOCAL_PX, (1e-3, 1e-2))


def test_still_imu_and_still_tracks_is_static(rng):
    imu, cfg = _still_imu(rng), StillnessConfig()
    xy = rng.uniform(-0.5, 0.5, (50, 2))
    first, last = _frame(0, np.arange(50), xy), _frame(500_000_000, np.arange(50), xy + 1e-5)
    assert is_static(imu, first, last, cfg, NOMINAL_FOCAL_PX, (1e-3, 1e-2))
    # With no image evidence at all, the IMU decides.
    empty = _frame(500_000_000, np.zeros(0, np.int64), np.zeros((0, 2)))
    assert is_static(imu, first, empty, cfg, NOMINAL_FOCAL_PX, (1e-3, 1e-2))


def test_a_stop_after_motion_is_told_from_the_start(rng):
    # The window's oldest-pose prior holds a still keyframe tighter only in a stop after the body moved: a start's
    # stillness is its first pose prior's (holding it again cost a 60 s street its ATE, docs/results.md).
    imu = _still_imu(rng, 1000)
    detector = StillnessDetector(StillnessConfig(), NOMINAL_FOCAL_PX, 1e-3, 1e-2)
    ids, xy = np.arange(50), rng.uniform(-0.5, 0.5, (50, 2))
    shifts = [0.0] * 8 + [0.05] * 12  # still at the start, one jump (the body moved), then still again
    last = _frame(0, ids, xy)
    for k, shift in enumerate(shifts, start=1):
        obs = _frame(k * 100_000_000, ids, xy + shift)
        detector.add_zero_velocity(gtsam.NonlinearFactorGraph(), k, obs, last, imu, k * 0.1)
        last = obs
    still = {round(t_s / 0.1) for t_s in detector.zero_velocity_times_s}  # keyframe k stands at k * 0.1 s
    assert set(range(1, 9)) <= still and 9 not in still  # the start, not the jump
    assert detector.still_after_motion == still - set(range(1, 9)) and len(detector.still_after_motion) >= 5


def test_the_oldest_still_keyframe_is_held_tighter():
    cfg = PriorConfig()
    estimate = gtsam.Values()
    estimate.insert(X(3), gtsam.Pose3())
    sigmas = []
    for still in (False, True):
        graph, priors = gtsam.NonlinearFactorGraph(), WindowPriors(cfg, HealthConfig())
        assert priors.add_oldest_pose(graph, 3, estimate, [], still)
        sigmas.append(graph.at(0).noiseModel().sigmas()[3:])
    np.testing.assert_allclose(sigmas[0], cfg.oldest_pose_pos_sigma_m)
    np.testing.assert_allclose(sigmas[1], cfg.oldest_still_pos_sigma_m)

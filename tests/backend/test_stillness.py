"""Static-start detection: a still IMU is not enough when the image says the body moves."""

import numpy as np

from mdvio.backend.config import StillnessConfig
from mdvio.backend.estimator import NOMINAL_FOCAL_PX
from mdvio.backend.initialization import is_static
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

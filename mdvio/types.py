"""The packets the pipeline stages pass to each other, defined once (data provider -> frontend -> backend).

Times are integer nanoseconds (`t_ns`), poses are 4x4 `T_a_b` (see docs/conventions), arrays are numpy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


@dataclass
class ImuBatch:
    """IMU samples in time order: `t_ns (N,)`, `gyro (N, 3)` rad/s and `accel (N, 3)` m/s^2 in the body frame."""

    t_ns: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray

    def __len__(self) -> int:
        return len(self.t_ns)

    def between(self, t0_ns: int, t1_ns: int) -> ImuBatch:
        """The samples with `t0_ns <= t < t1_ns`."""
        i0, i1 = np.searchsorted(self.t_ns, [t0_ns, t1_ns], side="left")
        return ImuBatch(self.t_ns[i0:i1], self.gyro[i0:i1], self.accel[i0:i1])


@dataclass
class Frame:
    """One camera frame; the image is decoded only when `load()` is called (None if it cannot be decoded)."""

    t_ns: int
    cam_id: int
    path: str
    loader: Callable[[str], np.ndarray | None] | None = field(repr=False, default=None)

    def load(self) -> np.ndarray | None:
        """The grayscale uint8 image `(H, W)`, or None when the file is missing or does not decode."""
        return self.loader(self.path) if self.loader is not None else None


@dataclass
class FrameObservations:
    """What the frontend hands the backend for one frame.

    `track_ids (N,)` int, `xy (N, 2)` undistorted normalised coordinates (x/z, y/z) in the camera frame,
    `class_probs (N, 3)` P(unstable, moving, static) or None when no classifier ran. With stereo, `xy_right (N, 2)`
    is the same tracks in the right camera (cam1), NaN where not matched; None in mono.

    `backfill`, when the tracks' class came some frames late (MD-Net's pass in flight), is what the newly admitted
    tracks saw before: `(frames_back (M,), track_ids (M,), xy (M, 2))`, each observation `frames_back` frames before
    this one (left camera).
    """

    t_ns: int
    track_ids: np.ndarray
    xy: np.ndarray
    class_probs: np.ndarray | None = None
    xy_right: np.ndarray | None = None
    backfill: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def subset(self, keep: np.ndarray) -> FrameObservations:
        """The observations of the tracks where `keep (N,)` is True (the backfill as it is)."""
        probs = None if self.class_probs is None else self.class_probs[keep]
        right = None if self.xy_right is None else self.xy_right[keep]
        return FrameObservations(self.t_ns, self.track_ids[keep], self.xy[keep], probs, right, self.backfill)


@dataclass
class StateEstimate:
    """The estimator's state at one frame: body pose `T_W_B` (4x4), velocity `v_W` and IMU biases."""

    t_ns: int
    T_W_B: np.ndarray
    v_W: np.ndarray = field(default_factory=lambda: np.zeros(3))
    bias_gyro: np.ndarray = field(default_factory=lambda: np.zeros(3))
    bias_accel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    is_keyframe: bool = False

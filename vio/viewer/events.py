"""What a run shows a viewer, as plain records: the pipeline makes them, `vio.viewer.run_view` hands them to the
writers (Rerun, MCAP), which turn them into their own formats. Nothing here draws or encodes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mdvio.classes import MOVING, STATIC, UNSTABLE
from mdvio.types import StateEstimate

UNKNOWN_CLASS = -1  # `FrameView.corners_class` of a tied corner, or of a frame without a classifier
# one colour per predicted class in every viewer output (RGB, 0-255)
CLASS_RGB: dict[int, tuple[int, int, int]] = {
    UNSTABLE: (230, 160, 30),
    MOVING: (230, 40, 40),
    STATIC: (40, 200, 90),
    UNKNOWN_CLASS: (160, 160, 160),
}


@dataclass(frozen=True)
class CameraSetup:
    """The run's left camera, once: intrinsics `K` (3x3), size, and its pose in the body `T_B_C` (4x4)."""

    K: np.ndarray
    width: int
    height: int
    T_B_C: np.ndarray


@dataclass
class FrameView:
    """One camera frame as the frontend left it.

    `corners_*`: the new FAST corners of this frame (before the motion filter; none where it detected nothing),
    their predicted class id (-1: tied, or no classifier) and whether each became a track. `tails`: the live
    tracks' last pixel positions, one `(n, 2)` polyline each, in `track_ids` order (`run_view` fills it).
    `class_map`: the classifier's class map on the frames it ran, at its own resolution (255: void). `jpeg`: the
    image encoded (`run_view`)."""

    index: int
    t_ns: int  # the camera's stamp (the sequence's clock)
    image: np.ndarray  # (H, W) uint8
    corners_uv: np.ndarray
    corners_class: np.ndarray
    corners_kept: np.ndarray
    track_ids: np.ndarray
    track_uv: np.ndarray
    n_tracks: int
    dropped: dict[str, int]  # corners (new or re-checked) the filter dropped on this frame, per predicted class
    stages_ms: dict[str, float]
    class_map: np.ndarray | None = None
    track_class: np.ndarray | None = None  # (n_tracks,) each live track's predicted class (None: no classifier)
    imu_t_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # IMU samples since the last frame
    imu_gyro: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    imu_accel: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    tails: list[np.ndarray] = field(default_factory=list)
    jpeg: bytes | None = None


@dataclass
class BackendView:
    """What the backend made of frame `index`: its causal states, the keyframes made final (smoothed), its time
    (None: no frame's, e.g. the last window's keyframes at the end) and after a keyframe the window's points
    (`(N, 3)`, world)."""

    index: int
    t_ns: int  # the frame's camera stamp
    states: list[StateEstimate]
    smoothed: list[StateEstimate]
    backend_ms: float | None
    points_W: np.ndarray | None = None


@dataclass(frozen=True)
class EventView:
    """Something that happened at `t_ns`: a reset, a split at an IMU gap, a failure (`kind`, as the report says)."""

    t_ns: int
    kind: str
    text: str


@dataclass(frozen=True)
class GroundTruthView:
    """The ground truth's positions in the estimate's world frame (aligned as `vio eval` aligns, se3), at `t_ns`."""

    t_ns: np.ndarray
    p_W: np.ndarray  # (N, 3)
    align: str = "se3"


@dataclass(frozen=True)
class TrajectoryView:
    """A whole trajectory from a file (`vio view` on a finished run): poses `T_W_B (N, 4, 4)` at `t_ns`, shown
    under `name` (e.g. `causal`, `smoothed`, or `SEQUENCE/VARIANT/causal` for a `vio batch` folder)."""

    name: str
    t_ns: np.ndarray
    T_W_B: np.ndarray


ViewItem = FrameView | BackendView | EventView | GroundTruthView | TrajectoryView

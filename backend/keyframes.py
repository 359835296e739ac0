"""Keyframe policy (time, parallax, track loss) and the image-flow measure it and stillness detection use."""

from __future__ import annotations

import numpy as np

from mdvio.backend.config import WindowConfig
from mdvio.types import FrameObservations


def median_flow_px(a: FrameObservations, b: FrameObservations, focal_px: float) -> tuple[float, int]:
    """Median displacement (px) of the tracks two frames share, and how many they share (inf, 0 if none)."""
    common, ia, ib = np.intersect1d(a.track_ids, b.track_ids, return_indices=True)
    if len(common) == 0:
        return float("inf"), 0
    return float(np.median(np.linalg.norm(a.xy[ia] - b.xy[ib], axis=1)) * focal_px), len(common)


class KeyframePolicy:
    """Decides whether a frame becomes a keyframe, relative to the last keyframe's observations."""

    def __init__(self, config: WindowConfig, focal_px: float) -> None:
        """`focal_px`: the camera's focal length, px (calibration)."""
        self.config, self.focal_px = config, focal_px

    def is_keyframe(self, obs: FrameObservations, last: FrameObservations) -> bool:
        """True when enough time passed, or (after the minimum interval) too many tracks were lost."""
        cfg = self.config
        dt = (obs.t_ns - last.t_ns) * 1e-9
        if dt >= cfg.keyframe_interval_s - 1e-4:
            return True
        if dt < cfg.keyframe_min_interval_s - 1e-4:
            return False
        _, shared = median_flow_px(obs, last, self.focal_px)
        return len(last.track_ids) > 0 and shared < cfg.keyframe_min_tracked_ratio * len(last.track_ids)

"""Run statistics the estimator gathers for its `report()`: how and when it started, per keyframe the
update time, window length and smart-factor count, and the time without parallax and the frames without vision."""

from __future__ import annotations

import numpy as np

# fewer tracks than this and a frame says nothing about the motion (the stillness test's minimum too)
MIN_VISION_TRACKS = 5


class EstimatorStats:
    """The start (first one only: re-initializations continue the same run) and per-keyframe update figures."""

    def __init__(self) -> None:
        self.init_mode: str | None = None  # "static" or "moving", None before the first start
        self.init_t_s: float | None = None  # sequence time of the first start, s
        self.init_scale_rel_sigma: float | None = None  # a moving first start's scale uncertainty (a share)
        self.timings_ms: list[float] = []
        self.window_sizes: list[int] = []
        self.factor_counts: list[int] = []
        self.no_parallax_s = 0.0
        self.frames_without_vision = 0

    def record_start(self, mode: str, t_s: float, scale_rel_sigma: float | None = None) -> None:
        """A start was made in `mode` at sequence time `t_s` (a moving one with that scale uncertainty); only the
        first is kept."""
        if self.init_mode is None:
            self.init_mode, self.init_t_s, self.init_scale_rel_sigma = mode, t_s, scale_rel_sigma

    def record_keyframe(self, ms: float, window_size: int, n_factors: int) -> None:
        """One keyframe update took `ms`, over `window_size` keyframes with `n_factors` smart factors."""
        self.timings_ms.append(ms)
        self.window_sizes.append(window_size)
        self.factor_counts.append(n_factors)

    def record_frame(self, n_tracks: int) -> None:
        """A frame after the start held `n_tracks` tracks."""
        self.frames_without_vision += n_tracks < MIN_VISION_TRACKS

    def record_no_parallax(self, dt_s: float) -> None:
        """The window had no parallax over the last `dt_s` seconds."""
        self.no_parallax_s += dt_s

    def keyframe_summary(self) -> dict[str, float]:
        """Medians of window size and smart-factor count, median and 95th percentile of the update time."""
        t = np.array(self.timings_ms) if self.timings_ms else np.zeros(1)
        return {
            "window_keyframes_median": float(np.median(self.window_sizes)) if self.window_sizes else 0.0,
            "smart_factors_median": float(np.median(self.factor_counts)) if self.factor_counts else 0.0,
            "backend_ms_median": round(float(np.median(t)), 3),
            "backend_ms_p95": round(float(np.percentile(t, 95)), 3),
        }

"""Track-length statistics of a run: how many frames each track id was output in (report.json's frontend part).

The observation-weighted mean is the length of the track an average observation belongs to, the number that
decides how much baseline the backend sees; for exponential lifetimes of mean m (the simulated frontend,
`datasets.synthetic.tracks`) it is 2 m.
"""

from __future__ import annotations

from collections import Counter

import numpy as np


class TrackLengths:
    """Counts frames per track id as frames come."""

    def __init__(self) -> None:
        self.frames_per_track: Counter = Counter()

    def add(self, track_ids: np.ndarray) -> None:
        """One output frame's track ids."""
        self.frames_per_track.update(np.asarray(track_ids, np.int64).tolist())

    def summary(self) -> dict[str, float]:
        """Tracks seen, and their length in frames: mean, median, p90 and the observation-weighted mean."""
        n = np.array(list(self.frames_per_track.values()), float)
        if n.size == 0:
            return {"tracks": 0}
        return {
            "tracks": int(n.size),
            "mean": round(float(n.mean()), 2),
            "median": float(np.median(n)),
            "p90": float(np.percentile(n, 90)),
            "observation_weighted_mean": round(float((n * n).sum() / n.sum()), 2),
        }

"""`vio classify --sequence PATH --belief`: which tracks the motion belief let into the estimator, frame by frame.

The sequence is run as `vio run` runs it (MD-Net, IMU, the smoother, motion evidence on); every frame gets
`<t_ns>_belief.png`, the image with each live track drawn green where the estimator used it and red where the
belief held it out (it moves, or it looks movable and has not yet earned its place), and `belief_summary.json`
counts tracks and observations: the share of tracks believed static at their last frame, and of observations used.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from mdvio.types import Frame

USED_BGR, HELD_OUT_BGR = (0, 200, 0), (0, 0, 255)


class BeliefOverlays:
    """A `UsedTracksObserver` (`vio.pipeline.frame_loop`) that draws each frame's tracks and counts the belief's
    verdicts."""

    def __init__(self, out_dir: str | Path, frames: list[Frame]) -> None:
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.paths = {f.t_ns: f for f in frames}
        self.last_used: dict[int, bool] = {}  # track -> used on its newest frame
        self.observations = self.used = 0
        self.frames = 0

    def __call__(self, t_ns: int, track_ids: np.ndarray, uv: np.ndarray, used_ids: np.ndarray) -> None:
        """Draw one frame's tracks (`track_ids (N,)` at pixels `uv (N, 2)`, those in `used_ids` used)."""
        used = np.isin(track_ids, used_ids)
        self.observations += len(track_ids)
        self.used += int(used.sum())
        self.last_used.update(zip(track_ids.tolist(), used.tolist(), strict=True))
        frame = self.paths.get(int(t_ns))
        gray = None if frame is None else frame.load()
        if gray is None:
            return
        bgr = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
        for (u, v), ok in zip(np.rint(uv).astype(int), used.tolist(), strict=True):
            cv2.circle(bgr, (int(u), int(v)), 3, USED_BGR if ok else HELD_OUT_BGR, -1, cv2.LINE_AA)
        cv2.imwrite(str(self.out_dir / f"{int(t_ns)}_belief.png"), bgr)
        self.frames += 1

    def summary(self) -> dict:
        """Tracks, the share believed static (used) at their last frame, and the share of observations used."""
        n = len(self.last_used)
        return {
            "frames_drawn": self.frames,
            "tracks": n,
            "tracks_static_at_end": round(sum(self.last_used.values()) / max(n, 1), 4),
            "observations": self.observations,
            "observations_used": round(self.used / max(self.observations, 1), 4),
        }

    def write_summary(self) -> dict:
        """Write `belief_summary.json` and return it."""
        summary = self.summary()
        (self.out_dir / "belief_summary.json").write_text(json.dumps(summary, indent=2))
        return summary

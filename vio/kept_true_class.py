"""The filter's purity on a sequence with labels: the true class of every corner the frontend kept.

`vio run` counts it when the sequence has `mav0/cam0/labels/<t_ns>.png` (as `vio synth` writes), so every run
and ablation reports which share of its new tracks started on unstable, moving or static ground truth.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from mdvio.classes import CLASS_NAMES


class KeptTrueClass:
    """Counts of the true class (label pixel at the rounded corner) of kept corners; void or missing labels
    are counted apart."""

    def __init__(self, labels_dir: str | Path) -> None:
        self.labels_dir = Path(labels_dir)
        self.counts = np.zeros(len(CLASS_NAMES), np.int64)
        self.void = 0

    def add(self, t_ns: int, uv: np.ndarray | None) -> None:
        """Count the corners `uv (N, 2)` kept on the frame of `t_ns`."""
        if uv is None or len(uv) == 0:
            return
        labels = cv2.imread(str(self.labels_dir / f"{int(t_ns)}.png"), cv2.IMREAD_UNCHANGED)
        if labels is None or labels.ndim != 2:
            self.void += len(uv)
            return
        h, w = labels.shape
        cols = np.clip(np.rint(uv[:, 0]).astype(int), 0, w - 1)
        rows = np.clip(np.rint(uv[:, 1]).astype(int), 0, h - 1)
        true = labels[rows, cols]
        known = true < len(CLASS_NAMES)
        self.counts += np.bincount(true[known], minlength=len(CLASS_NAMES))
        self.void += int((~known).sum())

    def summary(self) -> dict:
        """`{unstable, moving, static}` shares of the labelled kept corners, with the counts behind them."""
        total = int(self.counts.sum())
        shares = {c: round(float(n) / max(total, 1), 4) for c, n in zip(CLASS_NAMES, self.counts, strict=True)}
        return shares | {"corners_labelled": total, "corners_void": self.void}

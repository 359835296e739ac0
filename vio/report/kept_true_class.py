"""The filter's purity on a sequence with labels: the true class of every corner the frontend kept, and, where the
sequence has motion truth, the true motion of every observation the estimator used.

`vio run` counts the classes when the sequence has `mav0/cam0/labels/<t_ns>.png` (as `vio synth` writes), so every
run and ablation reports which share of its new tracks started on unstable, moving or static ground truth. With
`mav0/cam0/moving_now/<t_ns>.png` beside them (1 where the pixel moves at that instant) it also reports the share of
used observations that actually move, and the share of corners on static-but-movable things (parked cars,
standing people: class moving, not moving now) whose track the estimator used at least once.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from mdvio.classes import CLASS_NAMES, MOVING

_MOVING_NOW = 1


def _read(path: Path) -> np.ndarray | None:
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    return image if image is not None and image.ndim == 2 else None


def _at(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    h, w = image.shape
    cols = np.clip(np.rint(uv[:, 0]).astype(int), 0, w - 1)
    rows = np.clip(np.rint(uv[:, 1]).astype(int), 0, h - 1)
    return image[rows, cols]


class KeptTrueClass:
    """Counts of the true class (label pixel at the rounded corner) of kept corners; void or missing labels
    are counted apart. With motion truth, also the used observations' true motion (`add_used`)."""

    def __init__(self, labels_dir: str | Path) -> None:
        self.labels_dir = Path(labels_dir)
        self.moving_dir = self.labels_dir.parent / "moving_now"
        self.has_motion_truth = self.moving_dir.is_dir()
        self.counts = np.zeros(len(CLASS_NAMES), np.int64)
        self.void = 0
        self.used = self.used_moving = 0  # observations the estimator used, and of them those that move
        self.movable_detected = 0  # new corners on static-but-movable pixels
        self.movable_tracks: set[int] = set()  # tracks born there that the frontend kept
        self.movable_used: set[int] = set()  # ... and that the estimator used at least once
        self._cache: dict[int, tuple[np.ndarray | None, np.ndarray | None]] = {}

    def _images(self, t_ns: int) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The class labels and the motion truth of the frame `t_ns` (None where missing), read once."""
        t_ns = int(t_ns)
        if t_ns not in self._cache:
            moving = _read(self.moving_dir / f"{t_ns}.png") if self.has_motion_truth else None
            self._cache[t_ns] = (_read(self.labels_dir / f"{t_ns}.png"), moving)
        return self._cache[t_ns]

    def add(self, t_ns: int, uv: np.ndarray | None) -> None:
        """Count the corners `uv (N, 2)` kept on the frame of `t_ns`."""
        if uv is None or len(uv) == 0:
            return
        labels, _ = self._images(t_ns)
        if labels is None:
            self.void += len(uv)
            return
        true = _at(labels, uv)
        known = true < len(CLASS_NAMES)
        self.counts += np.bincount(true[known], minlength=len(CLASS_NAMES))
        self.void += int((~known).sum())

    def add_detected(
        self, t_ns: int, detected_uv: np.ndarray | None, kept_ids: np.ndarray | None, kept_uv: np.ndarray | None
    ) -> None:
        """The new corners of a frame before the filter, and the ids and pixels of those that became tracks."""
        if not self.has_motion_truth or detected_uv is None or len(detected_uv) == 0:
            return
        labels, moving = self._images(t_ns)
        if labels is None or moving is None:
            return
        self.movable_detected += int(self._movable(labels, moving, detected_uv).sum())
        if kept_ids is not None and kept_uv is not None and len(kept_ids):
            self.movable_tracks.update(kept_ids[self._movable(labels, moving, kept_uv)].tolist())

    @staticmethod
    def _movable(labels: np.ndarray, moving: np.ndarray, uv: np.ndarray) -> np.ndarray:
        return (_at(labels, uv) == MOVING) & (_at(moving, uv) == 0)

    def add_used(self, t_ns: int, track_ids: np.ndarray, uv: np.ndarray) -> None:
        """The observations `track_ids (N,)` at pixels `uv (N, 2)` the estimator used on the frame of `t_ns`; the
        frame's images are not needed afterwards."""
        labels, moving = self._images(t_ns)
        self._cache.pop(int(t_ns), None)
        if moving is None or len(track_ids) == 0:
            return
        self.used += len(track_ids)
        self.used_moving += int((_at(moving, uv) == _MOVING_NOW).sum())
        self.movable_used.update(set(track_ids.tolist()) & self.movable_tracks)

    def summary(self) -> dict:
        """`{unstable, moving, static}` shares of the labelled kept corners, with the counts behind them; with
        motion truth `used_moving_now` (share of used observations that move) and `static_movable_used` (share of
        the new corners on static-but-movable things whose track was used)."""
        total = int(self.counts.sum())
        shares = {c: round(float(n) / max(total, 1), 4) for c, n in zip(CLASS_NAMES, self.counts, strict=True)}
        out = shares | {"corners_labelled": total, "corners_void": self.void}
        if self.has_motion_truth:
            out |= {
                "used_observations": self.used,
                "used_moving_now": round(self.used_moving / max(self.used, 1), 4),
                "static_movable_corners": self.movable_detected,
                "static_movable_used": round(len(self.movable_used) / max(self.movable_detected, 1), 4),
            }
        return out

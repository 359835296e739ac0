"""FAST corners (OpenCV) with grid bucketing for an even spread, a feature cap, and a border margin."""

from __future__ import annotations

import cv2
import numpy as np

from mdvio.frontend.config import FrontendConfig

_DEFAULT = FrontendConfig()  # the defaults below are the config's, never a second copy


def config_corners(
    image: np.ndarray, config: FrontendConfig, max_features: int | None = None, mask: np.ndarray | None = None
) -> np.ndarray:
    """FAST corners of `image` as the frontend detects them under `config` (`max_features` None: the config's)."""
    det = config.detection
    cap = det.max_features if max_features is None else max_features
    return detect_fast(image, det.fast_threshold, cap, (det.grid_rows, det.grid_cols), det.border_px, mask)


def detect_fast(
    image: np.ndarray,
    threshold: int = _DEFAULT.detection.fast_threshold,
    max_features: int = _DEFAULT.detection.max_features,
    grid: tuple[int, int] = (_DEFAULT.detection.grid_rows, _DEFAULT.detection.grid_cols),
    border_px: int = _DEFAULT.detection.border_px,
    mask: np.ndarray | None = None,
) -> np.ndarray:
    """FAST-9 corners with non-maximum suppression, spread over a `grid` (rows, cols) and capped.

    Every cell gets an equal share of `max_features` (its strongest corners); the share left unused by
    textureless cells goes to the strongest remaining corners anywhere. Corners closer than `border_px` to the
    border are dropped so every network window and KLT patch around them lies inside the image.

    Args:
        image: `(H, W)` uint8 grayscale.
        threshold: FAST intensity threshold, grey levels (0-255).
        max_features: cap on the number returned.
        grid: bucketing grid as (rows, cols).
        border_px: margin kept free of corners, pixels.
        mask: optional `(H, W)` uint8, non-zero where corners are allowed.

    Returns:
        `(N, 2)` float32 pixel coordinates `(u, v)`, strongest first within each cell, `N <= max_features`.
    """
    if image.ndim != 2 or image.dtype != np.uint8:
        raise ValueError(f"detect_fast wants a (H, W) uint8 image, got {image.shape} {image.dtype}")
    h, w = image.shape
    detector = cv2.FastFeatureDetector.create(threshold=int(threshold), nonmaxSuppression=True)
    keypoints = detector.detect(image, mask)
    if not keypoints or max_features <= 0:
        return np.zeros((0, 2), np.float32)
    uv = np.array([kp.pt for kp in keypoints], np.float32)
    score = np.array([kp.response for kp in keypoints], np.float32)
    inside = (uv[:, 0] >= border_px) & (uv[:, 0] < w - border_px) & (uv[:, 1] >= border_px) & (uv[:, 1] < h - border_px)
    uv, score = uv[inside], score[inside]
    return uv[bucket(uv, score, (h, w), grid, max_features)]


def bucket(uv: np.ndarray, score: np.ndarray, shape: tuple[int, int], grid: tuple[int, int], cap: int) -> np.ndarray:
    """Indices of at most `cap` points: the best `cap / cells` per grid cell, then the best of the rest."""
    if len(uv) == 0:
        return np.zeros(0, np.int64)
    rows, cols = grid
    h, w = shape
    cell = np.minimum((uv[:, 1] * rows / h).astype(int), rows - 1) * cols + np.minimum(
        (uv[:, 0] * cols / w).astype(int), cols - 1
    )
    per_cell = max(1, cap // (rows * cols))
    order = np.lexsort((-score, cell))  # by cell, strongest first
    sorted_cells = cell[order]
    rank = np.arange(len(order)) - np.searchsorted(sorted_cells, sorted_cells, side="left")
    first = order[rank < per_cell]
    rest = order[rank >= per_cell]
    first = first[np.argsort(-score[first], kind="stable")][:cap]
    extra = rest[np.argsort(-score[rest], kind="stable")][: cap - len(first)]
    return np.concatenate([first, extra])

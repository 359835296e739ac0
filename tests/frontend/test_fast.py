"""FAST detection: threshold, grid bucketing, cap, border margin, mask."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mdvio.frontend.fast import bucket, detect_fast
from tests.helpers import shared_path


def _euroc_image() -> np.ndarray:
    path = shared_path("euroc_v101_micro", "mav0", "cam0", "data", "1403715273262142976.png")
    return cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)


def test_corners_respect_cap_border_and_spread_over_the_grid():
    img = _euroc_image()
    h, w = img.shape
    uv = detect_fast(img, threshold=15, max_features=240, grid=(4, 6), border_px=20)
    assert 200 <= len(uv) <= 240
    assert uv[:, 0].min() >= 20 and uv[:, 0].max() < w - 20 and uv[:, 1].min() >= 20 and uv[:, 1].max() < h - 20
    cells = (uv[:, 1] * 4 // h).astype(int) * 6 + (uv[:, 0] * 6 // w).astype(int)
    counts = np.bincount(cells, minlength=24)
    # without bucketing the strongest 240 FAST corners of this frame fill far fewer cells
    raw = cv2.FastFeatureDetector_create(15).detect(img)
    strongest = sorted(raw, key=lambda k: -k.response)[:240]
    raw_cells = {int(k.pt[1] * 4 // h) * 6 + int(k.pt[0] * 6 // w) for k in strongest}
    assert (counts > 0).sum() > len(raw_cells)
    assert counts.max() <= 240


def test_higher_threshold_gives_fewer_corners():
    img = _euroc_image()
    counts = [len(detect_fast(img, t, max_features=100000, border_px=16)) for t in (10, 20, 40)]
    assert counts[0] > counts[1] > counts[2] > 0


def test_mask_excludes_regions_and_bad_input_is_rejected():
    img = _euroc_image()
    mask = np.full(img.shape, 255, np.uint8)
    mask[:, : img.shape[1] // 2] = 0
    uv = detect_fast(img, 15, 300, mask=mask)
    assert len(uv) > 0 and uv[:, 0].min() >= img.shape[1] // 2
    with pytest.raises(ValueError, match="uint8"):
        detect_fast(img.astype(np.float32))
    assert detect_fast(np.zeros((60, 80), np.uint8)).shape == (0, 2)


def test_bucket_takes_the_strongest_per_cell_then_the_best_rest():
    uv = np.array([[5, 5], [6, 6], [7, 7], [95, 95]], np.float32)  # three in the top-left cell, one bottom-right
    score = np.array([1.0, 3.0, 2.0, 0.5])
    idx = bucket(uv, score, (100, 100), (2, 2), cap=4)  # one per cell first
    assert list(idx[:2]) == [1, 3] and list(idx[2:]) == [2, 0]
    assert list(bucket(uv, score, (100, 100), (2, 2), cap=2)) == [1, 3]

"""KLT with the forward-backward check on a texture moved by a known shift."""

from __future__ import annotations

import cv2
import numpy as np

from mdvio.frontend.fast import detect_fast
from mdvio.frontend.tracker import track_klt


def _texture(rng, h=240, w=320) -> np.ndarray:
    noise = rng.uniform(0, 255, (h // 4, w // 4)).astype(np.float32)
    return cv2.GaussianBlur(cv2.resize(noise, (w, h), interpolation=cv2.INTER_CUBIC), (0, 0), 1.0).clip(0, 255)


def test_klt_follows_a_known_subpixel_shift(rng):
    base = _texture(rng)
    shift = np.array([3.4, -2.2])
    warp = np.float32([[1, 0, shift[0]], [0, 1, shift[1]]])
    prev = base.astype(np.uint8)
    cur = cv2.warpAffine(base, warp, (base.shape[1], base.shape[0]), flags=cv2.INTER_CUBIC).astype(np.uint8)
    uv = detect_fast(prev, 10, 150, (4, 4), border_px=24)
    new_uv, ok = track_klt(prev, cur, uv)
    assert ok.mean() > 0.9
    err = np.linalg.norm(new_uv[ok] - (uv[ok] + shift), axis=1)
    assert np.median(err) < 0.1


def test_forward_backward_check_rejects_points_whose_content_changed(rng):
    base = _texture(rng).astype(np.uint8)
    cur = base.copy()
    cur[:, 160:] = _texture(np.random.default_rng(99))[:, 160:]  # right half replaced by new content
    uv = detect_fast(base, 10, 200, (4, 4), border_px=24)
    new_uv, ok = track_klt(base, cur, uv)
    left, right = uv[:, 0] < 140, uv[:, 0] > 180
    assert ok[left].mean() > 0.9
    assert ok[right].mean() < 0.2
    assert track_klt(base, cur, np.zeros((0, 2)))[0].shape == (0, 2)

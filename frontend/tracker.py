"""Pyramidal KLT tracking between consecutive frames, with a forward-backward consistency check."""

from __future__ import annotations

import cv2
import numpy as np

from mdvio.frontend.config import FrontendConfig

_DEFAULT = FrontendConfig()  # the defaults of a caller without a config are the pipeline's


def track_klt(
    prev_image: np.ndarray,
    cur_image: np.ndarray,
    prev_uv: np.ndarray,
    predicted_uv: np.ndarray | None = None,
    win_px: int = _DEFAULT.tracking.klt_win_px,
    levels: int = _DEFAULT.tracking.klt_levels,
    fb_max_px: float = _DEFAULT.tracking.fb_max_px,
    border_px: float = _DEFAULT.detection.border_px / 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Track `prev_uv` from `prev_image` into `cur_image`.

    A point survives when KLT converges both ways, the backward track lands within `fb_max_px` of where it
    started, and the new position is at least `border_px` inside the image.

    Args:
        prev_image: `(H, W)` uint8, the previous image.
        cur_image: `(H, W)` uint8, the current image.
        prev_uv: `(N, 2)` pixels in the previous image.
        predicted_uv: optional `(N, 2)` initial guess (e.g. rotated by the gyro), pixels.
        win_px: KLT window side, pixels.
        levels: pyramid levels above the base.
        fb_max_px: forward-backward tolerance, pixels.
        border_px: margin, pixels.

    Returns:
        `(N, 2)` float32 positions in the current image and `(N,)` bool ok.
    """
    prev_uv = np.asarray(prev_uv, np.float32).reshape(-1, 1, 2)
    n = len(prev_uv)
    if n == 0:
        return np.zeros((0, 2), np.float32), np.zeros(0, bool)
    win = (win_px, win_px)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)
    flags = 0
    guess = None
    if predicted_uv is not None:
        guess = np.asarray(predicted_uv, np.float32).reshape(-1, 1, 2).copy()
        flags = cv2.OPTFLOW_USE_INITIAL_FLOW
    cur_uv, st_f, _ = cv2.calcOpticalFlowPyrLK(
        prev_image, cur_image, prev_uv, guess, flags=flags, winSize=win, maxLevel=levels, criteria=criteria
    )
    back_guess = prev_uv.copy()
    back_uv, st_b, _ = cv2.calcOpticalFlowPyrLK(
        cur_image,
        prev_image,
        cur_uv,
        back_guess,
        flags=cv2.OPTFLOW_USE_INITIAL_FLOW,
        winSize=win,
        maxLevel=levels,
        criteria=criteria,
    )
    cur_uv, back_uv = cur_uv.reshape(-1, 2), back_uv.reshape(-1, 2)
    h, w = cur_image.shape
    ok = (st_f.ravel() == 1) & (st_b.ravel() == 1)
    ok &= np.linalg.norm(back_uv - prev_uv.reshape(-1, 2), axis=1) <= fb_max_px
    ok &= np.isfinite(cur_uv).all(axis=1)
    ok &= (cur_uv[:, 0] >= border_px) & (cur_uv[:, 0] <= w - 1 - border_px)
    ok &= (cur_uv[:, 1] >= border_px) & (cur_uv[:, 1] <= h - 1 - border_px)
    return cur_uv.astype(np.float32), ok

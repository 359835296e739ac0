"""Stereo: each live track of the left image found in the right one (KLT), kept when the epipolar geometry of the
calibrated pair agrees and the point lies in front of both cameras (VINS-Fusion and OpenVINS track left to
right the same way)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from mdvio.calib.camera import CameraModel
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.tracker import track_klt

_DEFAULT = FrontendConfig()  # the defaults of a caller without a config are the pipeline's


@dataclass(frozen=True)
class StereoRig:
    """The right camera, and the left camera's pose in it (`T_C1_C0`, 4x4)."""

    right: CameraModel
    T_C1_C0: np.ndarray


def _skew(t: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])


def epipolar_error_px(xy0: np.ndarray, xy1: np.ndarray, T_C1_C0: np.ndarray, focal_px: float) -> np.ndarray:
    """Sampson distance (px) of normalised left/right pairs `(N, 2)` to the rig's epipolar geometry."""
    E = _skew(T_C1_C0[:3, 3]) @ T_C1_C0[:3, :3]
    f0 = np.column_stack([xy0, np.ones(len(xy0))])
    f1 = np.column_stack([xy1, np.ones(len(xy1))])
    Ef0, Etf1 = f0 @ E.T, f1 @ E
    num = np.einsum("ni,ni->n", f1, Ef0)
    den = Ef0[:, 0] ** 2 + Ef0[:, 1] ** 2 + Etf1[:, 0] ** 2 + Etf1[:, 1] ** 2
    return focal_px * np.abs(num) / np.sqrt(np.maximum(den, 1e-300))


def depths_in_both(xy0: np.ndarray, xy1: np.ndarray, T_C1_C0: np.ndarray) -> np.ndarray:
    """Depths `(N, 2)` along each ray (left, right) of the least-squares ray intersection."""
    R, t = T_C1_C0[:3, :3], T_C1_C0[:3, 3]
    a = np.column_stack([xy0, np.ones(len(xy0))]) @ R.T  # left rays in the right frame
    b = np.column_stack([xy1, np.ones(len(xy1))])
    # lambda0 * a + t = lambda1 * b, in least squares: [a, -b] [l0, l1]^T = -t
    A = np.stack([a, -b], axis=2)  # (N, 3, 2)
    AtA = np.einsum("nki,nkj->nij", A, A)
    Atb = np.einsum("nki,k->ni", A, -t)
    det = AtA[:, 0, 0] * AtA[:, 1, 1] - AtA[:, 0, 1] ** 2
    det = np.where(np.abs(det) > 1e-12, det, np.nan)
    l0 = (AtA[:, 1, 1] * Atb[:, 0] - AtA[:, 0, 1] * Atb[:, 1]) / det
    l1 = (AtA[:, 0, 0] * Atb[:, 1] - AtA[:, 0, 1] * Atb[:, 0]) / det
    return np.column_stack([l0, l1])


def match_stereo(
    left: np.ndarray,
    right: np.ndarray,
    uv_left: np.ndarray,
    xy_left: np.ndarray,
    rig: StereoRig,
    win_px: int = _DEFAULT.stereo.stereo_win_px,
    levels: int = _DEFAULT.tracking.klt_levels,
    fb_max_px: float = _DEFAULT.stereo.stereo_fb_max_px,
    max_epipolar_px: float = _DEFAULT.stereo.stereo_max_epipolar_px,
) -> np.ndarray:
    """The right camera's normalised coordinates `(N, 2)` of the left tracks (pixels `uv_left`, normalised
    `xy_left`), NaN where unmatched.

    KLT starts from where a point at infinity would appear (the rig's rotation applied), so only the disparity
    is left to search, on a right image scaled to the left one's mean brightness: KLT assumes constant brightness
    and the EuRoC pair's exposures differ (`vio run --stereo` reports `stereo_matched_per_frame_mean`).
    """
    n = len(uv_left)
    out = np.full((n, 2), np.nan)
    if n == 0:
        return out
    f0 = np.column_stack([xy_left, np.ones(n)]) @ rig.T_C1_C0[:3, :3].T
    ahead = f0[:, 2] > 1e-6
    guess = np.asarray(uv_left, np.float32).copy()
    guess[ahead] = rig.right.distort(f0[ahead, :2] / f0[ahead, 2:3])
    gain = float(left.mean()) / max(float(right.mean()), 1.0)
    right = cv2.convertScaleAbs(right, alpha=gain) if abs(gain - 1.0) > 0.02 else right
    uv_right, ok = track_klt(left, right, uv_left, guess, win_px, levels, fb_max_px, 0.0)
    xy_right = np.asarray(rig.right.undistort_points(uv_right.astype(np.float64)), np.float64)
    ok &= np.isfinite(xy_right).all(axis=1) & np.isfinite(xy_left).all(axis=1)
    focal = 0.5 * (float(rig.right.fx) + float(rig.right.fy))
    with np.errstate(invalid="ignore"):
        ok &= epipolar_error_px(xy_left, xy_right, rig.T_C1_C0, focal) <= max_epipolar_px
        ok &= (depths_in_both(xy_left, xy_right, rig.T_C1_C0) > 0).all(axis=1)
    out[ok] = xy_right[ok]
    return out

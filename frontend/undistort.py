"""Pixel -> undistorted normalised coordinates, behind one small interface.

The frontend takes any camera with `fx, fy` and `undistort_points(uv (N,2) px) -> (N,2) normalised`, which
`calib.camera.CameraModel` provides. `OpenCvRadtan` is a stand-in built on `cv2.undistortPoints` for callers
that hold only K and radial-tangential coefficients.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np


class PointUndistorter(Protocol):
    """What the frontend needs from a camera model."""

    fx: float
    fy: float

    def undistort_points(self, uv: np.ndarray) -> np.ndarray:
        """`(N, 2)` pixels -> `(N, 2)` undistorted normalised `(x/z, y/z)`."""
        ...


@dataclass
class OpenCvRadtan:
    """Pinhole + radial-tangential (k1, k2, p1, p2) undistortion with OpenCV."""

    fx: float
    fy: float
    cx: float
    cy: float
    dist: np.ndarray

    @property
    def K(self) -> np.ndarray:
        """The 3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def undistort_points(self, uv: np.ndarray) -> np.ndarray:
        """`(N, 2)` pixels -> `(N, 2)` normalised coordinates."""
        uv = np.asarray(uv, np.float64).reshape(-1, 1, 2)
        if len(uv) == 0:
            return np.zeros((0, 2))
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
        # iterate to convergence: the default 5 fixed iterations leave errors towards the corners
        dist = np.asarray(self.dist, np.float64)
        return cv2.undistortPoints(uv, self.K, dist, None, None, None, criteria).reshape(-1, 2)

"""The camera's rotation between two frames from their tracked points alone, with its covariance.

What the online calibration (`backend/online_calibration.py`) compares with the gyro: it must not contain the
IMU, so it is vision only; the gyro's rotation is just where the iterations start. With parallax the model is the
epipolar one (`x1 ~ R_1_0 x0 + t`, Sampson distances, rotation and the translation's direction); when the points
move like a pure rotation (a standing camera, a camera turning in place), the epipolar constraint cannot pin the
rotation and the model is the rotation-only one (`x1 ~ R_1_0 x0`, reprojection errors). Both are Gauss-Newton with
Huber weights, on undistorted normalised coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.calib.transform import skew

_ITERATIONS = 6
_HUBER = 1.5  # in units of the point sigma
_MIN_INLIER_SHARE = 0.5
_OUTLIER_SIGMAS = 3.0
_CONVERGED = 1e-7  # rad (and unit-vector) step: far below the rotation's sigma


def exp_so3(v: np.ndarray) -> np.ndarray:
    """The rotation matrix of rotation vector `v (3,)` (Rodrigues; small numpy, no per-call overhead)."""
    angle = float(np.sqrt(v @ v))
    K = skew(np.asarray(v, float))
    if angle < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(angle) / angle * K + (1.0 - np.cos(angle)) / angle**2 * (K @ K)


@dataclass(frozen=True)
class TwoViewRotation:
    """`R_1_0` (frame-0 directions in camera 1), its covariance `cov (3, 3)` (rad^2, of a left perturbation
    `Exp(d) R_1_0`), the inlier count, and whether the rotation-only model explained the points."""

    R_1_0: np.ndarray
    cov: np.ndarray
    n_inliers: int
    rotation_only: bool


def _project(R: np.ndarray, x0: np.ndarray) -> np.ndarray:
    p = x0 @ R.T
    return p[:, :2] / p[:, 2:3]


def _huber_weights(r: np.ndarray, sigma: float, iteration: int) -> np.ndarray:
    """Per-point weights of residual norms `r (N,)`: Huber, and from the third iteration on, none beyond the
    outlier bound (Huber alone lets a few movers pull the rotation by sigmas)."""
    k = _HUBER * sigma
    w = np.where(r <= k, 1.0, k / np.maximum(r, 1e-15))
    return w if iteration < 2 else np.where(r < _OUTLIER_SIGMAS * sigma, w, 0.0)


def _rotation_only(x0: np.ndarray, x1: np.ndarray, R: np.ndarray, sigma: float):
    """Gauss-Newton of `x1 = pi(Exp(d) R x0)`: the rotation, its covariance, the residual norms."""
    for it in range(_ITERATIONS):
        p = x0 @ R.T
        z = p[:, 2]
        r = (p[:, :2] / z[:, None] - x1[:, :2]).reshape(-1)
        # d pi(Exp(d) p) / d d = dpi/dp @ (-[p]x)
        dpi = np.zeros((len(p), 2, 3))
        dpi[:, 0, 0] = dpi[:, 1, 1] = 1.0 / z
        dpi[:, 0, 2] = -p[:, 0] / z**2
        dpi[:, 1, 2] = -p[:, 1] / z**2
        J = (dpi @ -skew(p)).reshape(-1, 3)
        w = np.repeat(_huber_weights(np.linalg.norm(r.reshape(-1, 2), axis=1), sigma, it), 2)
        H = J.T @ (w[:, None] * J)
        step = np.linalg.solve(H + 1e-12 * np.eye(3), -J.T @ (w * r))
        R = exp_so3(step) @ R
        if np.linalg.norm(step) < _CONVERGED:
            break
    res = np.linalg.norm(_project(R, x0) - x1[:, :2], axis=1)
    return R, H, res


def _sampson(E: np.ndarray, x0: np.ndarray, x1: np.ndarray) -> np.ndarray:
    """Sampson distances of essential matrices `E (B, 3, 3)` -> `(B, N)`."""
    Ex0 = x0 @ np.swapaxes(E, 1, 2)
    Etx1 = x1 @ E
    num = np.sum(x1 * Ex0, axis=-1)
    den = np.sqrt(Ex0[..., 0] ** 2 + Ex0[..., 1] ** 2 + Etx1[..., 0] ** 2 + Etx1[..., 1] ** 2)
    return num / np.maximum(den, 1e-15)


def _tangent_basis(t: np.ndarray) -> np.ndarray:
    """Two unit vectors orthogonal to the unit vector `t`, as columns `(3, 2)`."""
    a = np.eye(3)[int(np.argmin(np.abs(t)))]
    b1 = np.cross(t, a)
    b1 /= np.linalg.norm(b1)
    return np.stack([b1, np.cross(t, b1)], axis=1)


_EPS = 1e-7
_ROTATION_STEPS = np.stack([np.eye(3)] + [exp_so3(_EPS * e) for e in np.eye(3)])  # identity, then +eps per axis


def _epipolar(x0: np.ndarray, x1: np.ndarray, R: np.ndarray, sigma: float):
    """Gauss-Newton of the Sampson distances over the rotation and the translation's direction."""
    # the translation's direction at the start rotation: t . (R x0 x x1) = 0 for every point
    c = np.cross(x0 @ R.T, x1)
    t = np.linalg.eigh(c.T @ c)[1][:, 0]
    for it in range(_ITERATIONS):
        basis = _tangent_basis(t)
        ts = t + _EPS * basis.T
        ts /= np.linalg.norm(ts, axis=1, keepdims=True)
        # the residual, then its change along each of the 3 rotation and 2 translation directions, in one pass
        Rs = _ROTATION_STEPS @ R
        E = np.concatenate([skew(t) @ Rs, skew(ts) @ R])
        d = _sampson(E, x0, x1)
        r, J = d[0], ((d[1:] - d[0]) / _EPS).T
        w = _huber_weights(np.abs(r), sigma, it)
        H = J.T @ (w[:, None] * J)
        step = np.linalg.solve(H + 1e-12 * np.eye(5), -J.T @ (w * r))
        R = exp_so3(step[:3]) @ R
        t = t + basis @ step[3:]
        t /= np.linalg.norm(t)
        if np.linalg.norm(step) < _CONVERGED:
            break
    # the rotation's marginal information: the Schur complement of the translation's block
    H_rr = H[:3, :3] - H[:3, 3:] @ np.linalg.solve(H[3:, 3:] + 1e-12 * np.eye(2), H[3:, :3])
    return R, H_rr, np.abs(_sampson((skew(t) @ R)[None], x0, x1)[0])


def relative_rotation(
    xy0: np.ndarray, xy1: np.ndarray, R_init: np.ndarray, sigma: float, parallax_sigmas: float = 2.0
) -> TwoViewRotation | None:
    """The rotation `R_1_0` between two frames from matched normalised points `xy0, xy1 (N, 2)`.

    Args:
        xy0: the tracks in frame 0, undistorted normalised coordinates.
        xy1: the same tracks in frame 1.
        R_init: where the iterations start (the gyro's rotation); vision decides the result.
        sigma: one point's noise, normalised units (pixels over the focal length).
        parallax_sigmas: the rotation-only model is kept when its median residual is below this many sigmas.

    Returns:
        None when fewer than half the points fit either model (a frame of movers, a broken track set).
    """
    x0 = np.column_stack([xy0, np.ones(len(xy0))])
    x1 = np.column_stack([xy1, np.ones(len(xy1))])
    R = np.asarray(R_init, float)
    # parallax at the gyro's rotation: the start is within a small fraction of a degree of the truth, far less
    # than the parallax that makes the epipolar model the right one
    rotation_only = float(np.median(np.linalg.norm(_project(R, x0) - x1[:, :2], axis=1))) < parallax_sigmas * sigma
    R, H, res = (_rotation_only if rotation_only else _epipolar)(x0, x1, R, sigma)
    inliers = res < _OUTLIER_SIGMAS * sigma
    if inliers.mean() < _MIN_INLIER_SHARE:
        return None
    # the Huber-weighted information over the point sigma: the covariance of the rotation (left perturbation)
    cov = np.linalg.inv(H + 1e-18 * np.eye(3)) * sigma**2
    if not np.all(np.isfinite(cov)):
        return None
    return TwoViewRotation(Rotation.from_matrix(R).as_matrix(), cov, int(inliers.sum()), rotation_only)

"""Two-view outlier rejection on undistorted normalised points: essential-matrix RANSAC.

Convention: `x1 ~ R_1_0 @ x0 + t_1_0` (frame-0 points expressed in camera 1), `E = [t]x R`, `x1^T E x0 = 0`.
Without a rotation prior OpenCV's 5-point RANSAC runs; with the IMU rotation `R_1_0` known, a 2-point RANSAC
estimates the translation direction only (Kneip et al. style), which needs far fewer samples and does not
break down when the motion is a pure rotation.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from mdvio.calib.transform import skew

MIN_POINTS_5PT = 5
ROTATION_ONLY_FACTOR = 2.0  # rotation-only residual bound, in units of the RANSAC threshold
ROTATION_ONLY_SHARE = 0.9  # rotation-only model wins if it explains this share of the epipolar inliers
_CHUNK = 16  # 2-point hypotheses scored per numpy pass


def _iterations_needed(inlier_share: float, confidence: float) -> float:
    """RANSAC's sample count for a 2-point model: `log(1 - confidence) / log(1 - w^2)`."""
    good = min(max(inlier_share, 0.0), 1.0) ** 2
    if good >= 1.0:
        return 1.0
    if good <= 0.0 or confidence >= 1.0:
        return float("inf")
    return float(np.log(1.0 - confidence) / np.log(1.0 - good))


@dataclass
class RansacResult:
    """`inliers (N,)` bool, the essential matrix (None when too few points), and the inlier share."""

    inliers: np.ndarray
    E: np.ndarray | None
    inlier_ratio: float


def sampson_distance(E: np.ndarray, x0: np.ndarray, x1: np.ndarray) -> np.ndarray:
    """First-order geometric error of `x1^T E x0 = 0` in normalised units.

    Shape: `E (..., 3, 3)`, `x0, x1 (N, 3)` homogeneous -> `(..., N)`.
    """
    Ex0 = np.einsum("...ij,nj->...ni", E, x0)
    Etx1 = np.einsum("...ji,nj->...ni", E, x1)
    num = np.einsum("ni,...ni->...n", x1, Ex0) ** 2
    den = Ex0[..., 0] ** 2 + Ex0[..., 1] ** 2 + Etx1[..., 0] ** 2 + Etx1[..., 1] ** 2
    return np.sqrt(num / np.maximum(den, 1e-30))


def _homogeneous(xy: np.ndarray) -> np.ndarray:
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    return np.hstack([xy, np.ones((len(xy), 1))])


def ransac_essential(
    xy0: np.ndarray,
    xy1: np.ndarray,
    threshold: float,
    R_1_0: np.ndarray | None = None,
    confidence: float = 0.999,
    max_iters: int = 200,
    seed: int = 0,
) -> RansacResult:
    """Inliers of the two-view epipolar geometry between `xy0 (N, 2)` and `xy1 (N, 2)` normalised points.

    Args:
        xy0: `(N, 2)` normalised points in view 0.
        xy1: `(N, 2)` the same points in view 1.
        threshold: Sampson distance bound, normalised units (pixels / focal length).
        R_1_0: optional rotation prior from the IMU (camera 0 -> camera 1); selects the 2-point solver.
        confidence: RANSAC success probability (5-point solver).
        max_iters: hypothesis cap (a 5-point sample yields up to 10 hypotheses).
        seed: RNG seed, so results repeat.

    Returns:
        The result; with fewer than 5 points (2 with the prior) every point counts as an inlier and E is None.
    """
    n = len(xy0)
    x0, x1 = _homogeneous(xy0), _homogeneous(xy1)
    if R_1_0 is not None:
        return _ransac_known_rotation(x0, x1, np.asarray(R_1_0, float), threshold, max_iters, seed, confidence)
    if n < MIN_POINTS_5PT:
        return RansacResult(np.ones(n, bool), None, 1.0 if n else 0.0)
    cv2.setRNGSeed(seed)
    try:
        E, mask = cv2.findEssentialMat(
            x0[:, :2], x1[:, :2], np.eye(3), method=cv2.RANSAC, prob=confidence, threshold=threshold, maxIters=max_iters
        )
    except cv2.error:
        # OpenCV's 5-point solver fails on exactly repeated points (a still camera, a duplicated frame): with no
        # parallax at all every track is consistent, so nothing is rejected
        return RansacResult(np.ones(n, bool), None, 1.0)
    if E is None or mask is None:
        return RansacResult(np.zeros(n, bool), None, 0.0)
    # findEssentialMat may stack several solutions; score each on all points and keep the best
    candidates = E.reshape(-1, 3, 3)
    errors = sampson_distance(candidates, x0, x1)
    best = int(np.argmax((errors <= threshold).sum(axis=1)))
    E, inliers = candidates[best], errors[best] <= threshold
    # a minimal 5-point sample carries its noise into E: one least-squares pass over the inliers
    if inliers.sum() >= 8:
        E_ref = essential_from_inliers(x0[inliers], x1[inliers])
        refined = sampson_distance(E_ref, x0, x1) <= threshold
        if refined.sum() >= inliers.sum():
            E, inliers = E_ref, refined
    return RansacResult(inliers, E, float(inliers.mean()))


def essential_from_inliers(x0: np.ndarray, x1: np.ndarray) -> np.ndarray:
    """Linear 8-point E from `(N >= 8, 3)` homogeneous matches, projected onto the essential manifold."""
    A = np.einsum("ni,nj->nij", x1, x0).reshape(len(x0), 9)
    E = np.linalg.svd(A, full_matrices=False)[2][-1].reshape(3, 3)
    U, _, Vt = np.linalg.svd(E)
    return U @ np.diag([1.0, 1.0, 0.0]) @ Vt


def _ransac_known_rotation(
    x0: np.ndarray,
    x1: np.ndarray,
    R_1_0: np.ndarray,
    threshold: float,
    max_iters: int,
    seed: int,
    confidence: float = 0.999,
) -> RansacResult:
    """2-point RANSAC for the translation direction: each match gives `t . ((R x0) x x1) = 0`.

    Hypotheses are scored in chunks and the loop stops once `confidence` is reached for the best inlier share so
    far: at a high inlier share one chunk is plenty, and scoring all `max_iters` would dominate the frontend's
    RANSAC stage (bench/bench_frontend.py times it).
    """
    n = len(x0)
    if n < 2:
        return RansacResult(np.ones(n, bool), None, 1.0 if n else 0.0)
    rng = np.random.default_rng(seed)
    a = np.cross(x0 @ R_1_0.T, x1)  # (N, 3) constraint normals
    first = rng.integers(0, n, max_iters)
    pairs = np.stack([first, (first + rng.integers(1, n, max_iters)) % n], axis=1)  # two distinct indices
    t = np.cross(a[pairs[:, 0]], a[pairs[:, 1]])
    norm = np.linalg.norm(t, axis=1, keepdims=True)
    # a zero norm means both samples have no parallax (pure rotation): any t fits, try the best-fit one below
    t = np.where(norm > 1e-12, t / np.maximum(norm, 1e-12), np.array([0.0, 0.0, 1.0]))
    best, best_count = 0, -1
    for start in range(0, max_iters, _CHUNK):
        counts = (sampson_distance(skew(t[start : start + _CHUNK]) @ R_1_0, x0, x1) <= threshold).sum(axis=1)
        if counts.max() > best_count:
            best, best_count = start + int(np.argmax(counts)), int(counts.max())
        if start + _CHUNK >= _iterations_needed(best_count / n, confidence):
            break
    inliers = sampson_distance(skew(t[best]) @ R_1_0, x0, x1) <= threshold
    if inliers.sum() >= 2:
        # refine: t is the null vector of the inliers' constraint normals
        t_ref = np.linalg.svd(a[inliers], full_matrices=False)[2][-1]
        refined = sampson_distance(skew(t_ref) @ R_1_0, x0, x1) <= threshold
        if refined.sum() >= inliers.sum():
            inliers, t[best] = refined, t_ref
    # without parallax every t fits, and outliers slide along the arbitrary epipolar lines: if the rotation alone
    # explains nearly as many points, use its (2-D) residual instead
    rotated = x0 @ R_1_0.T
    ahead = rotated[:, 2] > 1e-9
    residual = np.linalg.norm(rotated[:, :2] / np.where(ahead, rotated[:, 2], 1.0)[:, None] - x1[:, :2], axis=1)
    rotation_only = ahead & (residual <= ROTATION_ONLY_FACTOR * threshold)
    if rotation_only.sum() >= ROTATION_ONLY_SHARE * inliers.sum():
        inliers = rotation_only
    return RansacResult(inliers, skew(t[best]) @ R_1_0, float(inliers.mean()))

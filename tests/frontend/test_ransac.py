"""Two-view RANSAC on normalised points, with and without the IMU rotation prior."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mdvio.calib.transform import skew
from mdvio.frontend.ransac import _iterations_needed, ransac_essential, sampson_distance


def _two_views(rng, n=200, outlier_share=0.3, translation=(0.3, 0.05, 0.1), noise=0.5 / 460):
    """Points seen from camera 0 and camera 1 (`p_1 = R_1_0 p_0 + t_1_0`); returns xy0, xy1, R, outlier mask."""
    p0 = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-2, 2, n), rng.uniform(4, 12, n)])
    R_1_0 = Rotation.from_rotvec([0.02, -0.05, 0.03]).as_matrix()
    p1 = p0 @ R_1_0.T + np.asarray(translation)
    xy0 = p0[:, :2] / p0[:, 2:]
    xy1 = p1[:, :2] / p1[:, 2:] + rng.normal(0, noise, (n, 2))
    outlier = rng.random(n) < outlier_share
    xy1[outlier] += rng.uniform(-0.05, 0.05, (outlier.sum(), 2))  # ~10-20 px jumps
    return xy0, xy1, R_1_0, outlier


THRESHOLD = 1.5 / 460  # 1.5 px at a 460 px focal length
T_1_0 = np.array([0.3, 0.05, 0.1])


def _true_epipolar_error(xy0, xy1, R_1_0, t=T_1_0):
    """Sampson distance under the true geometry: an outlier that lands on its epipolar line is undetectable."""
    h0, h1 = np.column_stack([xy0, np.ones(len(xy0))]), np.column_stack([xy1, np.ones(len(xy1))])
    return sampson_distance(skew(t) @ R_1_0, h0, h1)


def _assert_agrees_with_truth(inliers, true_error):
    assert np.mean(inliers[true_error < 0.5 * THRESHOLD]) > 0.95
    far = true_error > 2 * THRESHOLD
    assert far.sum() > 40 and np.mean(inliers[far]) < 0.05


def test_five_point_ransac_separates_inliers_from_outliers(rng):
    xy0, xy1, R_1_0, outlier = _two_views(rng)
    result = ransac_essential(xy0, xy1, threshold=THRESHOLD)
    _assert_agrees_with_truth(result.inliers, _true_epipolar_error(xy0, xy1, R_1_0))
    assert abs(result.inlier_ratio - result.inliers.mean()) < 1e-12


def test_rotation_prior_two_point_ransac_matches(rng):
    xy0, xy1, R_1_0, outlier = _two_views(rng)
    result = ransac_essential(xy0, xy1, threshold=THRESHOLD, R_1_0=R_1_0)
    _assert_agrees_with_truth(result.inliers, _true_epipolar_error(xy0, xy1, R_1_0))
    t = T_1_0 / np.linalg.norm(T_1_0)
    E_true = skew(t) @ R_1_0
    cos = abs(np.sum(result.E * E_true)) / (np.linalg.norm(result.E) * np.linalg.norm(E_true))
    assert cos > 0.99


@pytest.mark.parametrize("outlier_share", [0.02, 0.6])
def test_two_point_ransac_stops_early_without_losing_inliers(rng, outlier_share):
    xy0, xy1, R_1_0, _ = _two_views(rng, outlier_share=outlier_share)
    early = ransac_essential(xy0, xy1, threshold=THRESHOLD, R_1_0=R_1_0)
    exhaustive = ransac_essential(xy0, xy1, threshold=THRESHOLD, R_1_0=R_1_0, confidence=1.0)  # all 200
    true_error = _true_epipolar_error(xy0, xy1, R_1_0)
    assert np.mean(early.inliers[true_error < 0.5 * THRESHOLD]) > 0.95
    assert np.mean(early.inliers[true_error > 2 * THRESHOLD]) < 0.05
    assert abs(early.inlier_ratio - exhaustive.inlier_ratio) <= 0.01
    # 2-point samples needed for 99.9 %: 2.1 at 98 % inliers, 39.6 at 40 %
    assert _iterations_needed(0.98, 0.999) < 3 and 39 < _iterations_needed(0.4, 0.999) < 40


def test_pure_rotation_with_prior_keeps_all_good_points(rng):
    xy0, xy1, R_1_0, outlier = _two_views(rng, translation=(0, 0, 0))
    result = ransac_essential(xy0, xy1, threshold=THRESHOLD, R_1_0=R_1_0)
    # no parallax: an outlier is any point off its rotated position, in whatever direction
    assert np.mean(result.inliers[~outlier]) > 0.95 and np.mean(result.inliers[outlier]) < 0.05


def test_too_few_points_are_all_inliers_and_sampson_is_zero_on_exact_data(rng):
    result = ransac_essential(np.zeros((3, 2)), np.zeros((3, 2)), 1e-3)
    assert result.E is None and result.inliers.all()
    xy0, xy1, R_1_0, _ = _two_views(rng, outlier_share=0.0, noise=0.0)
    t = np.array([0.3, 0.05, 0.1])
    h0, h1 = np.column_stack([xy0, np.ones(len(xy0))]), np.column_stack([xy1, np.ones(len(xy1))])
    assert sampson_distance(skew(t) @ R_1_0, h0, h1).max() < 1e-12


def test_identical_views_without_prior_keep_every_point(rng):
    # a still camera and a duplicated frame give exactly repeated points, on which OpenCV's 5-point solver raises
    xy = rng.uniform(-0.5, 0.5, (150, 2))
    result = ransac_essential(xy, xy.copy(), threshold=THRESHOLD)
    assert result.E is None and result.inliers.all() and result.inlier_ratio == 1.0

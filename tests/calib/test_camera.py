"""Camera models against OpenCV: projection, point undistortion, image undistortion maps, round trips."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mdvio.calib.camera import PinholeEquidistant, PinholeRadtan, make_camera
from mdvio.calib.euroc_defaults import EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION
from mdvio.errors import InputError

# TUM-VI cam0 (Kalibr equidistant), a real ~190 degree fisheye: its corners look beyond 90 degrees.
TUMVI_INTRINSICS = (190.97847715128717, 190.9733070521226, 254.93170605935475, 256.8974428996504)
TUMVI_EQUIDISTANT = (0.0034823894022493434, 0.0007150348452162257, -0.0020532361418706202, 0.00020293673591811182)
TIGHT = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-14)
PX_TOL = 1e-6


@pytest.fixture
def euroc_cam() -> PinholeRadtan:
    return make_camera("radial-tangential", EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION)


@pytest.fixture
def fisheye_cam() -> PinholeEquidistant:
    return make_camera("equidistant", TUMVI_INTRINSICS, TUMVI_EQUIDISTANT, (512, 512))


def random_pixels(cam, rng: np.random.Generator, n: int = 2000) -> np.ndarray:
    return rng.uniform([-0.5, -0.5], [cam.width - 0.5, cam.height - 0.5], size=(n, 2))


def fisheye_pixels_within_90_deg(cam, rng: np.random.Generator) -> np.ndarray:
    uv = random_pixels(cam, rng)
    return uv[np.isfinite(cam.undistort_points(uv)[:, 0])]


def test_radtan_project_matches_opencv(euroc_cam, rng):
    xy = euroc_cam.undistort_points(random_pixels(euroc_cam, rng))
    p_C = np.column_stack([xy, np.ones(len(xy))]) * rng.uniform(0.5, 20.0, size=(len(xy), 1))
    uv_cv, _ = cv2.projectPoints(p_C, np.zeros(3), np.zeros(3), euroc_cam.K, euroc_cam.dist)
    np.testing.assert_allclose(euroc_cam.project(p_C), uv_cv.reshape(-1, 2), atol=PX_TOL, rtol=0)


def test_radtan_undistort_matches_opencv(euroc_cam, rng):
    uv = random_pixels(euroc_cam, rng)
    xy_cv = cv2.undistortPoints(uv.reshape(-1, 1, 2), euroc_cam.K, euroc_cam.dist, criteria=TIGHT).reshape(-1, 2)
    xy = euroc_cam.undistort_points(uv)
    assert np.all(np.isfinite(xy)), "EuRoC's whole image must undistort"
    # compare in pixels of the undistorted camera
    np.testing.assert_allclose(xy * [euroc_cam.fx, euroc_cam.fy], xy_cv * [euroc_cam.fx, euroc_cam.fy], atol=PX_TOL)


def test_radtan_beats_opencv_default_iterations(euroc_cam):
    # why Newton: OpenCV's default 5 fixed-point iterations are visibly off in the EuRoC corners
    corner = np.array([[0.0, 0.0], [751.0, 479.0]])
    xy_cv = cv2.undistortPoints(corner.reshape(-1, 1, 2), euroc_cam.K, euroc_cam.dist).reshape(-1, 2)
    assert np.abs(euroc_cam.distort(xy_cv) - corner).max() > 0.005  # thousands of times PX_TOL: a real gap
    assert np.abs(euroc_cam.distort(euroc_cam.undistort_points(corner)) - corner).max() < PX_TOL


def test_equidistant_project_matches_opencv_fisheye(fisheye_cam, rng):
    xy = fisheye_cam.undistort_points(fisheye_pixels_within_90_deg(fisheye_cam, rng))
    p_C = np.column_stack([xy, np.ones(len(xy))]) * rng.uniform(0.5, 20.0, size=(len(xy), 1))
    uv_cv, _ = cv2.fisheye.projectPoints(
        p_C.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), fisheye_cam.K, fisheye_cam.dist
    )
    np.testing.assert_allclose(fisheye_cam.project(p_C), uv_cv.reshape(-1, 2), atol=PX_TOL, rtol=0)


def test_equidistant_undistort_matches_opencv_fisheye(fisheye_cam, rng):
    uv = fisheye_pixels_within_90_deg(fisheye_cam, rng)
    assert len(uv) > 1000, "most of the TUM-VI image lies within 90 degrees of the axis"
    xy_cv = cv2.fisheye.undistortPoints(uv.reshape(-1, 1, 2), fisheye_cam.K, fisheye_cam.dist, criteria=TIGHT)
    xy_cv = xy_cv.reshape(-1, 2)
    xy = fisheye_cam.undistort_points(uv)
    # beyond ~60 degrees x/z grows fast, so compare where a pixel of the undistorted camera means something:
    # the re-distorted pixels, and the normalised points scaled by the focal length where |xy| < 2
    np.testing.assert_allclose(fisheye_cam.distort(xy_cv), uv, atol=PX_TOL)
    near = np.linalg.norm(xy, axis=1) < 2.0
    np.testing.assert_allclose(xy[near] * fisheye_cam.fx, xy_cv[near] * fisheye_cam.fx, atol=PX_TOL)


@pytest.mark.parametrize("which", ["euroc_cam", "fisheye_cam"])
def test_undistort_distort_round_trip(which, rng, request):
    cam = request.getfixturevalue(which)
    uv = random_pixels(cam, rng)
    xy = cam.undistort_points(uv)
    ok = np.isfinite(xy[:, 0])
    np.testing.assert_allclose(cam.distort(xy[ok]), uv[ok], atol=PX_TOL)
    bearings = cam.unproject(uv)
    np.testing.assert_allclose(np.linalg.norm(bearings, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(cam.project(bearings[ok]), uv[ok], atol=PX_TOL)


def test_fisheye_sees_beyond_90_degrees(fisheye_cam):
    corner = np.array([[0.0, 0.0]])
    bearing = fisheye_cam.unproject(corner)
    assert bearing[0, 2] < 0, "the TUM-VI corner looks backwards"
    assert np.isnan(fisheye_cam.undistort_points(corner)).all(), "no z = 1 point for a backward ray"
    np.testing.assert_allclose(fisheye_cam.project(bearing), corner, atol=PX_TOL)


def test_radtan_behind_camera_is_nan(euroc_cam):
    assert np.isnan(euroc_cam.project(np.array([[0.1, 0.2, -1.0]]))).all()


def test_undistort_map_matches_opencv(euroc_cam, fisheye_cam):
    K_new = euroc_cam.K * [[0.8], [0.8], [1.0]]
    map_x, map_y = euroc_cam.undistort_map(K_new)
    cv_x, cv_y = cv2.initUndistortRectifyMap(
        euroc_cam.K, euroc_cam.dist, None, K_new, euroc_cam.resolution, cv2.CV_32FC1
    )
    # both float32: allow a few ulps at ~750 px
    np.testing.assert_allclose(map_x, cv_x, atol=1e-3)
    np.testing.assert_allclose(map_y, cv_y, atol=1e-3)
    fx, fy = fisheye_cam.undistort_map()
    cv_x, cv_y = cv2.fisheye.initUndistortRectifyMap(
        fisheye_cam.K, fisheye_cam.dist, np.eye(3), fisheye_cam.K, fisheye_cam.resolution, cv2.CV_32FC1
    )
    np.testing.assert_allclose(fx, cv_x, atol=1e-3)
    np.testing.assert_allclose(fy, cv_y, atol=1e-3)


def test_undistort_image_straightens_lines(euroc_cam):
    # a straight line in the world, drawn through the distorted camera, must come out straight
    t = np.linspace(-0.55, 0.55, 400)
    xy_line = np.column_stack([t, 0.35 + 0.1 * t])
    uv = euroc_cam.distort(xy_line)
    img = np.zeros((euroc_cam.height, euroc_cam.width), np.uint8)
    cv2.polylines(img, [np.round(uv * 16).astype(np.int32)], False, 255, 3, cv2.LINE_AA, shift=4)
    out = euroc_cam.undistort_image(img)
    cv_x, cv_y = cv2.initUndistortRectifyMap(
        euroc_cam.K, euroc_cam.dist, None, euroc_cam.K, euroc_cam.resolution, cv2.CV_32FC1
    )
    np.testing.assert_array_less(np.abs(out.astype(int) - cv2.remap(img, cv_x, cv_y, cv2.INTER_LINEAR)), 2)
    # per-column intensity centroid of the undistorted line vs. where the pinhole camera puts it
    columns = np.nonzero(out.sum(axis=0) > 400)[0][10:-10]  # away from the round line caps
    rows = np.arange(euroc_cam.height, dtype=float)
    centroid = (out[:, columns] * rows[:, None]).sum(axis=0) / out[:, columns].sum(axis=0)
    x = (columns - euroc_cam.cx) / euroc_cam.fx
    expected = euroc_cam.fy * (0.35 + 0.1 * x) + euroc_cam.cy
    assert len(columns) > 400
    assert np.abs(centroid - expected).max() < 0.3  # px
    bow = uv[:, 1] - np.polyval(np.polyfit(uv[:, 0], uv[:, 1], 1), uv[:, 0])
    assert np.abs(bow).max() > 5.0, "the distorted line must be visibly curved for this test to mean anything"


def test_make_camera_rejects_bad_input():
    with pytest.raises(InputError, match="unknown camera/distortion model 'omni'"):
        make_camera("omni", EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION)
    with pytest.raises(InputError, match="takes 4 coefficients"):
        make_camera("radtan", EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN[:3], EUROC_CAM0_RESOLUTION)
    assert isinstance(make_camera("pinhole-equi", TUMVI_INTRINSICS, TUMVI_EQUIDISTANT, (512, 512)), PinholeEquidistant)

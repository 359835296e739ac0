"""Stereo matching: the rig's epipolar geometry on exact points, and KLT left -> right on a real EuRoC pair."""

import numpy as np

from mdvio.calib.euroc_defaults import EUROC_T_B_C0, EUROC_T_B_C1
from mdvio.datasets.euroc.reader import open_euroc
from mdvio.frontend.fast import detect_fast
from mdvio.frontend.stereo import StereoRig, depths_in_both, epipolar_error_px, match_stereo
from tests.helpers import shared_path

T_C1_C0 = np.linalg.inv(EUROC_T_B_C1) @ EUROC_T_B_C0


def _exact_pairs(rng: np.random.Generator, n: int = 50) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p0 = np.column_stack([rng.uniform(-2, 2, (n, 2)), rng.uniform(1.0, 15.0, n)])
    p1 = p0 @ T_C1_C0[:3, :3].T + T_C1_C0[:3, 3]
    return p0[:, :2] / p0[:, 2:], p1[:, :2] / p1[:, 2:], np.column_stack([p0[:, 2], p1[:, 2]])


def test_exact_pairs_meet_the_epipolar_constraint_at_their_depth(rng):
    xy0, xy1, z = _exact_pairs(rng)
    assert epipolar_error_px(xy0, xy1, T_C1_C0, 458.0).max() < 1e-6
    np.testing.assert_allclose(depths_in_both(xy0, xy1, T_C1_C0), z, rtol=1e-6)  # rays (x, y, 1): depth = z
    # a 3 px vertical slip breaks the (horizontal) epipolar line; a 3 px slip along it does not
    assert np.median(epipolar_error_px(xy0, xy1 + [0.0, 3.0 / 458.0], T_C1_C0, 458.0)) > 1.5
    assert epipolar_error_px(xy0, xy1 + [3.0 / 458.0, 0.0], T_C1_C0, 458.0).max() < 0.3


def test_real_pair_matches_half_the_corners_at_room_depths():
    seq = open_euroc(shared_path("euroc_v101_micro"))
    left_frame = seq.frames(0)[10]
    right_frame = {f.t_ns: f for f in seq.frames(1)}[left_frame.t_ns]
    left, right = left_frame.load(), right_frame.load()
    uv = detect_fast(left, 20, 150, (4, 6), 16, None)
    xy = seq.cam0.camera.undistort_points(uv.astype(float))
    rig = StereoRig(seq.cam1.camera, np.linalg.inv(seq.cam1.T_B_C) @ seq.cam0.T_B_C)
    xy_right = match_stereo(left, right, uv, xy, rig)
    ok = np.isfinite(xy_right).all(axis=1)
    assert ok.sum() > 0.5 * len(uv)  # without the left-right brightness gain fewer than half match
    depth = depths_in_both(xy[ok], xy_right[ok], rig.T_C1_C0)[:, 0]
    assert 1.5 < np.median(depth) < 4.0  # V1_01's room seen from its start: walls 2-3 m away
    assert epipolar_error_px(xy[ok], xy_right[ok], rig.T_C1_C0, 458.0).max() <= 1.5

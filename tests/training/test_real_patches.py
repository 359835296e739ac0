"""Homographic patch pairs from real frames: the two patches of a pair show the same texture."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mdvio.errors import InputError
from mdvio.training.real_patches import homography_pairs, image_paths, mine_real_pairs, random_homography
from tests.helpers import patch_ncc, shared_path


def test_pairs_of_a_shifted_view_match_and_others_do_not(rng):
    texture = cv2.GaussianBlur(rng.integers(0, 255, (240, 320)).astype(np.uint8), (0, 0), 2.0)
    pairs = homography_pairs(texture, 60, rng, (0.0, 0.0, 0.0))  # a pure shift: the patches are the same pixels
    assert pairs.shape[1:] == (2, 32, 32) and len(pairs) > 20 and pairs.dtype == np.uint8
    same = patch_ncc(pairs[:, 0], pairs[:, 1])
    other = patch_ncc(pairs[:, 0], np.roll(pairs[:, 1], 1, axis=0))
    assert np.median(same) > 0.8 and np.median(other) < 0.3


def test_homographies_keep_the_centre_near_the_centre(rng):
    for _ in range(20):
        H = random_homography(rng, (360, 480), 25.0, 0.4, 0.12)
        centre = H @ np.array([240.0, 180.0, 1.0])
        assert np.linalg.norm(centre[:2] / centre[2] - [240, 180]) < 150


def test_real_folders_give_pairs_from_train_frames_only():
    camvid = shared_path("camvid")
    paths = image_paths(camvid)
    assert len(paths) == 367 and all(p.parent.name == "train" for p in paths)  # val is never mined
    assert len(image_paths(shared_path("euroc_v101_micro"))) == 95
    pairs = mine_real_pairs((str(camvid),), 3, 50, 0, 0.5, (25.0, 0.4, 0.12))
    np.testing.assert_array_equal(pairs, mine_real_pairs((str(camvid),), 3, 50, 0, 0.5, (25.0, 0.4, 0.12)))
    assert 60 < len(pairs) <= 150


def test_a_folder_without_frames_is_a_user_error(tmp_path):
    with pytest.raises(InputError, match="no frames found"):
        image_paths(tmp_path)

"""ORB, FREAK and MD-Net descriptors at given corners, on a real HPatches pair with known homography."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from mdvio.frontend.classifiers import MDNetClassifier
from mdvio.frontend.descriptors import make_descriptor
from mdvio.frontend.fast import detect_fast
from mdvio.frontend.mdnet import PRESETS, MDNet
from tests.helpers import shared_path


def _hpatches_pair() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    root = shared_path("acceptance", "hpatches_v_churchill")
    img1 = cv2.imread(str(root / "1.png"), cv2.IMREAD_GRAYSCALE)
    img2 = cv2.imread(str(root / "2.png"), cv2.IMREAD_GRAYSCALE)
    return img1, img2, np.loadtxt(root / "H_1_2")


def _corresponding_corners(img1, img2, H):
    uv1 = detect_fast(img1, 20, 300, border_px=40)
    uv2 = cv2.perspectiveTransform(uv1.reshape(-1, 1, 2).astype(np.float64), H).reshape(-1, 2)
    h, w = img2.shape
    inside = (uv2[:, 0] > 40) & (uv2[:, 0] < w - 40) & (uv2[:, 1] > 40) & (uv2[:, 1] < h - 40)
    return uv1[inside], uv2[inside].astype(np.float32)


@pytest.mark.parametrize("name", ["orb", "freak"])
def test_binary_descriptors_of_the_same_point_are_closer_than_of_others(name):
    img1, img2, H = _hpatches_pair()
    uv1, uv2 = _corresponding_corners(img1, img2, H)
    extractor = make_descriptor(name)
    d1, v1 = extractor.compute(img1, uv1, None)
    d2, v2 = extractor.compute(img2, uv2, None)
    ok = v1 & v2
    assert ok.mean() > 0.9 and d1.shape[1] == (32 if name == "orb" else 64)
    same = extractor.distance(d1[ok], d2[ok])
    other = extractor.distance(d1[ok], np.roll(d2[ok], 7, axis=0))
    assert np.median(same) < 0.6 * np.median(other)
    # the verification bound keeps most true matches and rejects most wrong ones
    assert np.mean(same <= extractor.max_distance) > 0.5 and np.mean(other <= extractor.max_distance) < 0.1


def test_mdnet_descriptors_come_from_the_network_pass_and_are_unit():
    torch.manual_seed(0)
    img1, _, _ = _hpatches_pair()
    classifier = MDNetClassifier(MDNet(PRESETS["cpu"]), num_threads=2)
    analysis = classifier.analyse(img1)
    uv = detect_fast(img1, 20, 100)
    desc, valid = make_descriptor("mdnet").compute(img1, uv, analysis)
    assert desc.shape == (len(uv), 128) and valid.all()
    np.testing.assert_allclose(np.linalg.norm(desc, axis=1), 1.0, atol=1e-5)
    with pytest.raises(ValueError, match="MD-Net analysis"):
        make_descriptor("mdnet").compute(img1, uv, None)
    assert make_descriptor("none") is None
    with pytest.raises(ValueError, match="unknown descriptor"):
        make_descriptor("sift")

"""The Table III measure on real street frames: consecutive frames agree with one epipolar geometry, unrelated
frames do not."""

from __future__ import annotations

import numpy as np

from mdvio.datasets.labelled.images import read_gray
from mdvio.frontend.classifiers import MDNetClassifier
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.two_view_inliers import METHODS, frame_features, inlier_ratio, sequence_inlier_ratios
from mdvio.frontend.weights import load_mdnet
from tests.helpers import shared_path


def test_every_method_scores_consecutive_frames_and_unrelated_ones_score_lower():
    root = shared_path("camvid")
    frames = [read_gray(root / "val" / f"0016E5_{n:05d}.png") for n in (7959, 7961, 7963)]
    net = MDNetClassifier(load_mdnet())
    result = sequence_inlier_ratios(frames, net)
    assert list(result) == list(METHODS)
    for row in result.values():
        assert row["pairs"] == 2 and 0.0 < row["inlier_ratio"] <= 1.0 and row["matches"] >= 8
    other = read_gray(root / "train" / "0001TP_006690.png")  # another street, another day
    cfg = FrontendConfig()
    a, b = (frame_features("orb", g, None, cfg, 500) for g in (frames[0], other))
    unrelated, _ = inlier_ratio(a, b, binary=True)
    assert unrelated < result["orb"]["inlier_ratio"] - 0.2
    assert np.isfinite(unrelated)

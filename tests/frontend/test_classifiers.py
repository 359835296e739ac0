"""Classifiers behind one interface: the label oracle on label images, MD-Net on real frames."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from mdvio.errors import InputError
from mdvio.frontend.classifiers import LabelOracle, MDNetAnalysis, MDNetClassifier
from mdvio.frontend.frontend import make_classifier
from mdvio.frontend.mdnet import PRESETS, MDNet
from tests.helpers import shared_path


def _write_labels(folder, t_ns: int, shape=(60, 80)) -> np.ndarray:
    labels = np.full(shape, 2, np.uint8)  # static
    labels[:, 40:] = 1  # right half moving
    labels[:10, :] = 0  # sky strip unstable
    labels[50:, :20] = 255  # void corner
    cv2.imwrite(str(folder / f"{t_ns}.png"), labels)
    return labels


def test_oracle_reads_class_shares_around_each_corner(tmp_path):
    _write_labels(tmp_path, 100)
    oracle = LabelOracle(tmp_path, radius_px=2)
    analysis = oracle.analyse(np.zeros((60, 80), np.uint8), 100)
    uv = np.array([[20.0, 30.0], [60.0, 30.0], [20.0, 3.0], [5.0, 57.0], [39.0, 30.0]])
    probs = analysis.class_probs_at(uv)
    np.testing.assert_allclose(probs[0], [0, 0, 1])
    np.testing.assert_allclose(probs[1], [0, 1, 0])
    np.testing.assert_allclose(probs[2], [1, 0, 0])
    np.testing.assert_allclose(probs[3], [1 / 3] * 3)  # all void: no information
    np.testing.assert_allclose(probs[4], [0, 0.4, 0.6])  # on the silhouette: 2 of 5 columns are moving
    assert analysis.descriptors_at(uv) is None
    assert analysis.class_probs_at(np.zeros((0, 2))).shape == (0, 3)  # a frame with no corners left


@pytest.mark.parametrize("u", [1, 2])  # 2: the cpu preset's descriptor cells, split in four
def test_mdnet_descriptors_are_read_on_their_own_grid(u):
    torch.manual_seed(0)
    probs = torch.softmax(torch.rand(1, 3, 6, 10), dim=1)
    desc = torch.nn.functional.normalize(torch.rand(1, 128, 6 * u, 10 * u), dim=1)
    analysis = MDNetAnalysis(probs, desc, input_scale=0.5)
    stride = 8 // u
    i, j = 3, 5  # a descriptor cell; its centre in camera pixels (centre-aligned resize to half resolution)
    centre = np.array([stride * j, stride * i]) + (stride - 1) / 2
    uv = ((centre + 0.5) / 0.5 - 0.5)[None]
    np.testing.assert_allclose(analysis.descriptors_at(uv)[0], desc[0, :, i, j].numpy(), atol=1e-6)


def test_oracle_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match="label folder not found"):
        LabelOracle(tmp_path / "nope")
    oracle = LabelOracle(tmp_path)
    with pytest.raises(InputError, match="7.png"):
        oracle.analyse(np.zeros((60, 80), np.uint8), 7)
    _write_labels(tmp_path, 8)
    with pytest.raises(InputError, match="expected"):
        oracle.analyse(np.zeros((30, 80), np.uint8), 8)
    cv2.imwrite(str(tmp_path / "9.png"), np.full((60, 80), 7, np.uint8))
    with pytest.raises(InputError, match="label ids"):
        oracle.analyse(np.zeros((60, 80), np.uint8), 9)


@pytest.mark.parametrize("preset", ["cpu", "paper"])
def test_mdnet_classifier_gives_probabilities_at_corners_of_a_real_frame(preset):
    torch.manual_seed(0)
    path = shared_path("euroc_v101_micro", "mav0", "cam0", "data", "1403715273262142976.png")
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)[:240, :376]
    classifier = MDNetClassifier(MDNet(PRESETS[preset]), num_threads=2)
    assert torch.get_num_threads() == 2
    analysis = classifier.analyse(img)
    scale = PRESETS[preset].input_scale
    assert analysis.probs.shape[-2:] == (round(240 * scale) // 8, round(376 * scale) // 8)
    uv = np.array([[20.0, 20.0], [200.0, 100.0], [360.0, 230.0]])
    probs = analysis.class_probs_at(uv)
    assert probs.shape == (3, 3)
    np.testing.assert_allclose(probs.sum(axis=1), 1.0, atol=1e-6)
    # the sample at a cell centre equals that cell of the map
    cell_centre = np.array([[(8 * 5 + 3.5 + 0.5) / scale - 0.5, (8 * 2 + 3.5 + 0.5) / scale - 0.5]])
    np.testing.assert_allclose(analysis.class_probs_at(cell_centre)[0], analysis.probs[0, :, 2, 5].numpy(), atol=1e-5)


def test_mdnet_input_scale_override_resizes_the_network_input():
    img = np.zeros((240, 376), np.uint8)
    default = make_classifier("mdnet", preset="cpu-fine")
    assert default.net.config.input_scale == 0.5
    larger = make_classifier("mdnet", preset="cpu-fine", input_scale=0.75)
    assert larger.net.config.input_scale == 0.75
    assert larger.analyse(img).probs.shape[-2:] == (180 // 8, 282 // 8)
    with pytest.raises(InputError, match="input scale"):
        make_classifier("mdnet", preset="cpu-fine", input_scale=0.0)

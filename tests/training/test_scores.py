"""Segmentation scores from a confusion matrix, on counts worked by hand."""

import numpy as np
import pytest
import torch

from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.mdnet import PRESETS, MDNet
from mdvio.training.evaluate import (
    confusion,
    corner_confusion,
    corner_pixels,
    iou_from_confusion,
    predict_labels,
    recall_precision_from_confusion,
)


def test_iou_recall_and_precision_of_a_known_confusion():
    labels = np.array([0, 0, 0, 0, 1, 1, 2, 2, 2, 2, 255])  # void (255) is not counted
    pred = np.array([0, 0, 0, 1, 1, 0, 2, 2, 2, 0, 1])
    conf = confusion(pred, labels)
    assert conf.tolist() == [[3, 1, 0], [1, 1, 0], [1, 0, 3]]
    iou = iou_from_confusion(conf)
    assert iou["unstable"] == pytest.approx(100 * 3 / 6) and iou["moving"] == pytest.approx(100 * 1 / 3)
    scores = recall_precision_from_confusion(conf)
    assert scores["recall"] == pytest.approx({"unstable": 75.0, "moving": 50.0, "static": 75.0})
    assert scores["precision"] == pytest.approx({"unstable": 60.0, "moving": 50.0, "static": 100.0})


def test_a_class_never_predicted_has_zero_precision_not_nan():
    conf = confusion(np.zeros(4, int), np.array([0, 1, 2, 2]))
    scores = recall_precision_from_confusion(conf)
    assert scores["precision"]["moving"] == 0.0 and scores["recall"]["unstable"] == 100.0


def test_a_logit_bias_shifts_the_decision_and_none_is_no_shift():
    torch.manual_seed(0)
    net = MDNet(PRESETS["cpu"]).eval()
    gray = np.random.default_rng(0).integers(0, 256, (64, 96), dtype=np.uint8)
    plain = predict_labels(net, gray)
    assert np.array_equal(predict_labels(net, gray, np.zeros(3)), plain)
    assert np.all(predict_labels(net, gray, np.array([0.0, 50.0, 0.0])) == 1)
    # a constant on every class changes no argmax: only the ratios of class weights matter
    assert np.array_equal(predict_labels(net, gray, np.full(3, -7.0)), plain)


def test_corner_confusion_counts_the_fast_corners_only_not_the_pixels():
    # corners only in the left half (noise), the right half flat; left unstable, right static
    gray = np.full((96, 160), 128, np.uint8)
    gray[:, :70] = np.random.default_rng(0).integers(0, 256, (96, 70), dtype=np.uint8)
    labels = np.full(gray.shape, 2, np.uint8)
    labels[:, :80] = 0
    labels[:4] = 255  # void rows are not counted, at corners as over pixels
    pred = np.full(gray.shape, 2, np.uint8)  # "static" everywhere: right on the pixels' half, wrong at every corner
    conf = corner_confusion(pred, labels, corner_pixels(gray))
    n = conf.sum()
    assert 20 < n <= FrontendConfig().detection.max_features
    assert conf[0, 2] == n  # every counted corner is an unstable one called static
    assert iou_from_confusion(confusion(pred, labels))["static"] == pytest.approx(100 * 80 / 160, abs=0.1)

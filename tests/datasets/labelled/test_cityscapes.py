"""The Cityscapes-layout reader on the real sample frame, and its errors on broken layouts."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest

from mdvio.datasets.labelled.cityscapes import CityscapesMotion, list_cityscapes, read_item
from mdvio.errors import InputError
from tests.helpers import shared_path

SAMPLE = ("cityscapes_sample",)
LABEL_FILE = "gtFine/val/frankfurt/frankfurt_000000_000294_gtFine_labelIds.png"
IMAGE_FILE = "leftImg8bit/val/frankfurt/frankfurt_000000_000294_leftImg8bit.png"


def test_lists_the_sample_frame():
    root = shared_path(*SAMPLE)
    items = list_cityscapes(root, "val")
    assert [(i.city, i.stem) for i in items] == [("frankfurt", "frankfurt_000000_000294")]


def test_mapping_matches_the_label_ids_image():
    root = shared_path(*SAMPLE)
    gray, labels = CityscapesMotion(root, "val")[0]
    ids = cv2.imread(str(root / LABEL_FILE), cv2.IMREAD_UNCHANGED)
    assert gray.shape == labels.shape == ids.shape == (128, 256)
    assert gray.dtype == np.uint8 and labels.dtype == np.uint8
    # Table I, checked id by id on the pixels present in this frame
    expected = {1: 255, 2: 255, 3: 255, 4: 1, 7: 2, 8: 2, 11: 2, 13: 2, 17: 2, 20: 2, 21: 0, 23: 0, 24: 1, 26: 1}
    assert set(np.unique(ids)) == set(expected)
    for label_id, motion in expected.items():
        assert np.all(labels[ids == label_id] == motion), label_id
    # road + building dominate this frame: static is the majority class
    counts = np.bincount(labels[labels != 255], minlength=3)
    assert counts.argmax() == 2 and counts.min() > 0


def test_gray_is_the_colour_image_converted():
    root = shared_path(*SAMPLE)
    gray, _ = CityscapesMotion(root, "val")[0]
    bgr = cv2.imread(str(root / IMAGE_FILE), cv2.IMREAD_COLOR)
    np.testing.assert_array_equal(gray, cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))


def test_scale_resizes_labels_without_blending():
    root = shared_path(*SAMPLE)
    gray, labels = read_item(list_cityscapes(root, "val")[0], scale=0.5)
    assert gray.shape == labels.shape == (64, 128)
    assert set(np.unique(labels)) <= {0, 1, 2, 255}


def test_missing_split_and_missing_labels_raise(tmp_path):
    root = shared_path(*SAMPLE)
    with pytest.raises(InputError, match="leftImg8bit/train"):
        list_cityscapes(root, "train")
    broken = tmp_path / "cs"
    (broken / "leftImg8bit/val/frankfurt").mkdir(parents=True)
    shutil.copy(root / IMAGE_FILE, broken / IMAGE_FILE)
    with pytest.raises(InputError, match="labelIds file missing"):
        list_cityscapes(broken, "val")

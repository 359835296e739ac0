"""The CamVid-style reader on the real frames, the packaged class maps, and the one labelled-folder interface."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mdvio.datasets.labelled.camvid import CamVidMotion, read_pair_list
from mdvio.datasets.labelled.images import open_labelled
from mdvio.datasets.labelled.motion_labels import class_map_lut, lut_from_map
from mdvio.errors import InputError
from tests.helpers import shared_path


def test_camvid_map_groups_the_eleven_classes_as_table_one():
    lut = class_map_lut("camvid")
    expected = {0: 0, 5: 0, 8: 1, 9: 1, 10: 1, 1: 2, 2: 2, 3: 2, 4: 2, 6: 2, 7: 2, 11: 255}
    assert {k: int(lut[k]) for k in expected} == expected


def test_class_maps_reject_unknown_attributes_and_repeated_ids():
    with pytest.raises(ValueError, match="unknown attribute"):
        lut_from_map({"parked": {1: "car"}})
    with pytest.raises(ValueError, match="listed twice"):
        lut_from_map({"static": {1: "a"}, "moving": {1: "b"}})


def test_val_split_reads_real_frames_with_mapped_labels():
    root = shared_path("camvid")
    ds = open_labelled(root, "val")
    assert isinstance(ds, CamVidMotion) and len(ds) == 101 and ds.names[0] == "0016E5_07959"
    gray, labels = ds[0]
    assert gray.shape == labels.shape == (360, 480) and gray.dtype == labels.dtype == np.uint8
    ids = cv2.imread(str(root / "valannot" / "0016E5_07959.png"), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(labels, class_map_lut("camvid")[ids])
    shares = np.bincount(labels[labels < 3], minlength=3) / labels.size
    assert shares.argmax() == 2 and shares[1] > 0.01  # a street with cars and cyclists in it


def test_scale_resizes_without_blending_ids():
    gray, labels = CamVidMotion(shared_path("camvid"), "val", scale=0.5)[3]
    assert gray.shape == labels.shape == (180, 240)
    assert set(np.unique(labels)) <= {0, 1, 2, 255}


def test_broken_list_files_are_one_line_errors(tmp_path):
    (tmp_path / "train.txt").write_text("a.png\n")
    with pytest.raises(InputError, match="train.txt:1: expected 'image label'"):
        read_pair_list(tmp_path, "train")
    (tmp_path / "train.txt").write_text("a.png b.png\n")
    with pytest.raises(InputError, match="a.png not found"):
        read_pair_list(tmp_path, "train")
    with pytest.raises(InputError, match="not a labelled layout"):
        open_labelled(tmp_path, "val")

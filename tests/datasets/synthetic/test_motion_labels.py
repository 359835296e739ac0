"""Table I of the paper as a lookup table."""

from __future__ import annotations

import numpy as np

from mdvio.classes import MOVING, STATIC, UNSTABLE, VOID
from mdvio.datasets.labelled.motion_labels import MOTION_LUT, cityscapes_to_motion


def test_table_one_classes() -> None:
    expected = {
        0: VOID, 1: VOID, 2: VOID, 3: VOID, 4: MOVING, 5: MOVING, 6: STATIC, 7: STATIC, 8: STATIC, 9: STATIC,
        10: STATIC, 11: STATIC, 12: STATIC, 13: STATIC, 14: STATIC, 15: STATIC, 16: STATIC, 17: STATIC, 18: STATIC,
        19: MOVING, 20: STATIC, 21: UNSTABLE, 22: UNSTABLE, 23: UNSTABLE, 24: MOVING, 25: MOVING, 26: MOVING,
        27: MOVING, 28: MOVING, 29: MOVING, 30: MOVING, 31: MOVING, 32: MOVING, 33: MOVING,
    }  # fmt: skip
    for label_id, motion in expected.items():
        assert MOTION_LUT[label_id] == motion, label_id
    assert MOTION_LUT.shape == (256,) and np.all(MOTION_LUT[34:] == VOID)


def test_maps_an_image() -> None:
    image = np.array([[7, 23], [26, 255]], dtype=np.uint8)
    np.testing.assert_array_equal(cityscapes_to_motion(image), [[STATIC, UNSTABLE], [MOVING, VOID]])

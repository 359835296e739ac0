"""Cityscapes semantic label ids -> motion attributes (the paper's Table I), as a 256-entry lookup table.

Motion-attribute ids follow docs/conventions: 0 unstable, 1 moving, 2 static, 255 void (ignored in the loss).
Use as `MOTION_LUT[label_ids]` on a uint8 `labelIds` image.
"""

from __future__ import annotations

import numpy as np

UNSTABLE, MOVING, STATIC, VOID = 0, 1, 2, 255
MOTION_CLASS_NAMES = ("unstable", "moving", "static")

# Cityscapes `labelIds` (cityscapesScripts labels.py) by motion attribute.
CITYSCAPES_UNSTABLE = {21: "vegetation", 22: "terrain", 23: "sky"}
CITYSCAPES_MOVING = {
    4: "static",  # Cityscapes' "static" class holds movable clutter (bins, signs on stands): Table I calls it moving
    5: "dynamic",
    19: "traffic light",
    24: "person",
    25: "rider",
    26: "car",
    27: "truck",
    28: "bus",
    29: "caravan",
    30: "trailer",
    31: "train",
    32: "motorcycle",
    33: "bicycle",
}
CITYSCAPES_STATIC = {
    6: "ground",
    7: "road",
    8: "sidewalk",
    9: "parking",
    10: "rail track",
    11: "building",
    12: "wall",
    13: "fence",
    14: "guard rail",
    15: "bridge",
    16: "tunnel",
    17: "pole",
    18: "polegroup",
    20: "traffic sign",
}
# Everything else (0 unlabeled, 1 ego vehicle, 2 rectification border, 3 out of roi, ids > 33) is void.


def _build_lut() -> np.ndarray:
    lut = np.full(256, VOID, dtype=np.uint8)
    for ids, motion in ((CITYSCAPES_UNSTABLE, UNSTABLE), (CITYSCAPES_MOVING, MOVING), (CITYSCAPES_STATIC, STATIC)):
        lut[list(ids)] = motion
    lut.setflags(write=False)
    return lut


MOTION_LUT = _build_lut()


def cityscapes_to_motion(label_ids: np.ndarray) -> np.ndarray:
    """Motion-attribute ids for a Cityscapes `labelIds` array `(H, W)` (any integer dtype, values 0..255)."""
    return MOTION_LUT[np.asarray(label_ids).astype(np.uint8, copy=False)]

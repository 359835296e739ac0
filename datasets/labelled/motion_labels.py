"""Semantic label ids -> motion attributes, as 256-entry lookup tables read from the class maps in
`datasets/labelled/class_maps/<name>.yaml` (the paper's Table I for Cityscapes; the same grouping for CamVid).

Motion-attribute ids are `mdvio.classes`' (0 unstable, 1 moving, 2 static, 255 void).
Use as `lut[label_ids]` on a uint8 label image.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import yaml

from mdvio.classes import CLASS_NAMES, VOID

CLASS_MAP_DIR = Path(__file__).resolve().parent / "class_maps"


def lut_from_map(class_map: dict) -> np.ndarray:
    """A read-only `(256,)` uint8 table from `{attribute name: {label id: label name}}`; unlisted ids are void.

    Raises:
        ValueError: for an unknown attribute name, an id outside 0..254, or an id listed twice.
    """
    lut = np.full(256, VOID, dtype=np.uint8)
    seen: set[int] = set()
    for attribute, ids in class_map.items():
        if attribute not in CLASS_NAMES:
            raise ValueError(f"class map: unknown attribute {attribute!r}, expected one of {CLASS_NAMES}")
        for label_id in ids or {}:
            if not isinstance(label_id, int) or not 0 <= label_id < VOID or label_id in seen:
                raise ValueError(f"class map: label id {label_id!r} invalid or listed twice")
            seen.add(label_id)
            lut[label_id] = CLASS_NAMES.index(attribute)
    lut.setflags(write=False)
    return lut


@cache
def class_map_lut(name: str) -> np.ndarray:
    """The lookup table of the packaged class map `name` (`cityscapes`, `camvid`)."""
    path = CLASS_MAP_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(f"no class map {name!r} in {CLASS_MAP_DIR}")
    return lut_from_map(yaml.safe_load(path.read_text(encoding="utf-8")))


MOTION_LUT = class_map_lut("cityscapes")  # the synthetic renderer draws Cityscapes label ids too


def cityscapes_to_motion(label_ids: np.ndarray) -> np.ndarray:
    """Motion-attribute ids for a Cityscapes `labelIds` array `(H, W)` (any integer dtype, values 0..255)."""
    return MOTION_LUT[np.asarray(label_ids).astype(np.uint8, copy=False)]

"""Cityscapes-layout reader: grayscale images and motion-attribute labels (the paper's Table I mapping).

Layout (as the official dataset and `vio synth` write it):
`<root>/leftImg8bit/<split>/<city>/<stem>_leftImg8bit.png` and
`<root>/gtFine/<split>/<city>/<stem>_gtFine_labelIds.png`.
Labels come back as motion ids (0 unstable, 1 moving, 2 static, 255 void), images as uint8 grayscale.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mdvio.datasets.labelled.images import read_pair
from mdvio.datasets.labelled.motion_labels import MOTION_LUT
from mdvio.errors import InputError

IMAGE_SUFFIX = "_leftImg8bit.png"
LABEL_SUFFIX = "_gtFine_labelIds.png"


@dataclass(frozen=True)
class CityscapesItem:
    """One annotated frame: its image and labelIds files, city and file stem."""

    image_path: Path
    label_path: Path
    city: str
    stem: str


def list_cityscapes(root: str | Path, split: str = "train") -> list[CityscapesItem]:
    """All frames of `split` under `root`, sorted by city and stem.

    Raises:
        InputError: when the split folder is missing, holds no images, or an image has no labelIds file.
    """
    root = Path(root)
    image_dir = root / "leftImg8bit" / split
    if not image_dir.is_dir():
        raise InputError(f"{image_dir}: no Cityscapes split folder (expected leftImg8bit/{split}/<city>/)")
    items = []
    for image_path in sorted(image_dir.glob(f"*/*{IMAGE_SUFFIX}")):
        city = image_path.parent.name
        stem = image_path.name[: -len(IMAGE_SUFFIX)]
        label_path = root / "gtFine" / split / city / f"{stem}{LABEL_SUFFIX}"
        if not label_path.is_file():
            raise InputError(f"{label_path}: labelIds file missing for {image_path}")
        items.append(CityscapesItem(image_path, label_path, city, stem))
    if not items:
        raise InputError(f"{image_dir}: no *{IMAGE_SUFFIX} files found")
    return items


def read_item(item: CityscapesItem, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Grayscale image `(H, W)` uint8 and motion labels `(H, W)` uint8, both resized by `scale`
    (`datasets.labelled.images.read_pair`).

    Raises:
        InputError: when a file cannot be decoded or the two sizes differ.
    """
    return read_pair(item.image_path, item.label_path, MOTION_LUT, scale)


class CityscapesMotion:
    """Indexable Cityscapes-layout split: `ds[i] -> (gray (H, W) uint8, motion labels (H, W) uint8)`."""

    def __init__(self, root: str | Path, split: str = "train", scale: float = 1.0) -> None:
        self.items = list_cityscapes(root, split)
        self.scale = scale
        self.names = [item.stem for item in self.items]

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        return read_item(self.items[index], self.scale)

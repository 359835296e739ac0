"""Cityscapes-layout reader: grayscale images and motion-attribute labels (the paper's Table I mapping).

Layout (as the official dataset and `vio synth` write it):
`<root>/leftImg8bit/<split>/<city>/<stem>_leftImg8bit.png` and
`<root>/gtFine/<split>/<city>/<stem>_gtFine_labelIds.png`.
Labels come back as motion ids (0 unstable, 1 moving, 2 static, 255 void), images as uint8 grayscale.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from datasets.motion_labels import cityscapes_to_motion
from vio.errors import InputError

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


def _read(path: Path, flags: int) -> np.ndarray:
    img = cv2.imread(str(path), flags)
    if img is None:
        raise InputError(f"{path}: cannot decode image")
    return img


def read_item(item: CityscapesItem, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Grayscale image `(H, W)` uint8 and motion labels `(H, W)` uint8, both resized by `scale`.

    The image is resized with area interpolation, the labels with nearest neighbour (ids must not blend).

    Raises:
        InputError: when a file cannot be decoded or the two sizes differ.
    """
    image = _read(item.image_path, cv2.IMREAD_UNCHANGED)
    gray = image if image.ndim == 2 else cv2.cvtColor(image[..., :3], cv2.COLOR_BGR2GRAY)
    if gray.dtype != np.uint8:
        raise InputError(f"{item.image_path}: expected an 8-bit image, got {gray.dtype}")
    label_ids = _read(item.label_path, cv2.IMREAD_UNCHANGED)
    if label_ids.ndim != 2:
        raise InputError(f"{item.label_path}: labelIds must be single-channel, got shape {label_ids.shape}")
    if label_ids.shape != gray.shape:
        raise InputError(f"{item.label_path}: size {label_ids.shape} differs from image {gray.shape}")
    labels = cityscapes_to_motion(label_ids)
    if scale != 1.0:
        size = (max(1, round(gray.shape[1] * scale)), max(1, round(gray.shape[0] * scale)))
        gray = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
        labels = cv2.resize(labels, size, interpolation=cv2.INTER_NEAREST)
    return gray, labels


class CityscapesMotion:
    """Indexable Cityscapes-layout split: `ds[i] -> (gray (H, W) uint8, motion labels (H, W) uint8)`."""

    def __init__(self, root: str | Path, split: str = "train", scale: float = 1.0) -> None:
        self.items = list_cityscapes(root, split)
        self.scale = scale

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        return read_item(self.items[index], self.scale)

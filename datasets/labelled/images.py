"""One interface over every labelled-image layout that `vio train --data` reads: Cityscapes
(`datasets.labelled.cityscapes`), CamVid-style list files (`datasets.labelled.camvid`) and EuRoC folders with
motion labels (`mav0/cam0/labels/`, as `vio synth` writes them).

A split is indexable: `split[i] -> (gray (H, W) uint8, motion labels (H, W) uint8)`, labels 0 unstable,
1 moving, 2 static, 255 void; `split.names[i]` is frame i's file stem.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from mdvio.errors import InputError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm")  # what an image folder may hold


class LabelledSplit(Protocol):
    """Frames with motion labels, in a fixed order."""

    names: list[str]

    def __len__(self) -> int: ...

    def __getitem__(self, index: int) -> tuple[np.ndarray, np.ndarray]: ...


def read_gray(path: Path) -> np.ndarray:
    """An 8-bit image file as grayscale `(H, W)` uint8 (colour converted with OpenCV's BGR2GRAY weights).

    Raises:
        InputError: when the file cannot be decoded or is not 8-bit.
    """
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise InputError(f"{path}: cannot decode image")
    gray = image if image.ndim == 2 else cv2.cvtColor(image[..., :3], cv2.COLOR_BGR2GRAY)
    if gray.dtype != np.uint8:
        raise InputError(f"{path}: expected an 8-bit image, got {gray.dtype}")
    return gray


def read_pair(image_path: Path, label_path: Path, lut: np.ndarray | None, scale: float = 1.0):
    """Grayscale image and motion labels `(H, W)` uint8, both resized by `scale` (area / nearest: ids never
    blend). `lut` maps the file's label ids to motion attributes (None: the file holds them already).

    Raises:
        InputError: when a file cannot be decoded, the label image is not single-channel, or the sizes differ.
    """
    gray = read_gray(image_path)
    ids = cv2.imread(str(label_path), cv2.IMREAD_UNCHANGED)
    if ids is None:
        raise InputError(f"{label_path}: cannot decode image")
    if ids.ndim != 2:
        raise InputError(f"{label_path}: label image must be single-channel, got shape {ids.shape}")
    if ids.shape != gray.shape:
        raise InputError(f"{label_path}: size {ids.shape} differs from image {gray.shape}")
    labels = ids.astype(np.uint8) if lut is None else lut[ids.astype(np.uint8)]
    if scale != 1.0:
        size = (max(1, round(gray.shape[1] * scale)), max(1, round(gray.shape[0] * scale)))
        interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
        gray = cv2.resize(gray, size, interpolation=interp)
        labels = cv2.resize(labels, size, interpolation=cv2.INTER_NEAREST)
    return gray, labels


class PairListSplit:
    """Frames given as `(image path, label path)` pairs, labels mapped through `lut` (None: motion ids)."""

    def __init__(self, pairs: list[tuple[Path, Path]], lut: np.ndarray | None, scale: float = 1.0) -> None:
        self.pairs, self.lut, self.scale = pairs, lut, scale
        self.names = [p[0].stem for p in pairs]

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        image_path, label_path = self.pairs[index]
        return read_pair(image_path, label_path, self.lut, self.scale)


def euroc_labelled(root: Path, scale: float = 1.0) -> PairListSplit:
    """The labelled frames of an EuRoC folder (`mav0/cam0/labels/<t_ns>.png` beside `data/<t_ns>.png`)."""
    cam = root / "mav0" / "cam0"
    pairs = [(cam / "data" / p.name, p) for p in sorted((cam / "labels").glob("*.png"))]
    for image_path, _ in pairs:
        if not image_path.is_file():
            raise InputError(f"{image_path}: missing image for its label file")
    return PairListSplit(pairs, None, scale)


def open_labelled(root: str | Path, split: str = "train", scale: float = 1.0) -> LabelledSplit:
    """The labelled frames of `root`, whatever its layout: Cityscapes (`leftImg8bit/<split>/`), a CamVid-style
    list file (`<split>.txt`), or EuRoC with `mav0/cam0/labels/` (no splits: every labelled frame).

    Raises:
        InputError: when the folder is none of these layouts or holds no labelled frame.
    """
    from mdvio.datasets.labelled.camvid import CamVidMotion  # the layouts import this module's helpers
    from mdvio.datasets.labelled.cityscapes import CityscapesMotion

    root = Path(root)
    if (root / "leftImg8bit").is_dir():
        ds: LabelledSplit = CityscapesMotion(root, split, scale)
    elif (root / f"{split}.txt").is_file():
        ds = CamVidMotion(root, split, scale)
    elif (root / "mav0" / "cam0" / "labels").is_dir():
        ds = euroc_labelled(root, scale)
    else:
        raise InputError(
            f"{root}: not a labelled layout (Cityscapes leftImg8bit/, a CamVid-style {split}.txt, "
            "or EuRoC with mav0/cam0/labels/)"
        )
    if len(ds) == 0:
        raise InputError(f"{root}: no labelled frames found")
    return ds

"""`vio classify`: MD-Net's motion classes for a folder of images, as the static-only filter sees them.

For each image it writes `<name>.png` (the filter's verdict as class ids 0 unstable, 1 moving, 2 static at the
image's full resolution, from the same bilinear up-sampling the filter samples corners with) and
`<name>_overlay.png` (the image tinted by class, the FAST corners the filter keeps drawn on it); `summary.json`
holds the class shares per image and, when label images are given, the confusion and IoU against them, of the
verdict (`iou`) and of the network's argmax (`iou_argmax`, the segmentation score).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from mdvio.classes import CLASS_NAMES
from mdvio.datasets.labelled.images import IMAGE_SUFFIXES, read_gray
from mdvio.datasets.labelled.motion_labels import class_map_lut
from mdvio.errors import InputError
from mdvio.frontend.classifiers import MDNetAnalysis, MDNetClassifier
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.fast import config_corners
from mdvio.frontend.motion_filter import DropRule, apply_motion_filter, decided_class
from mdvio.training.evaluate import confusion, iou_from_confusion

log = logging.getLogger(__name__)

CLASS_COLOURS_BGR = np.array([[255, 160, 0], [0, 0, 255], [0, 200, 0]], np.float32)  # unstable, moving, static
TINT = 0.4  # weight of the class colour in the overlay


def list_images(folder: str | Path) -> list[tuple[str, Path]]:
    """`(name, path)` of every image file in `folder` (not recursive), sorted by name.

    Raises:
        InputError: when the folder is missing or holds no image file.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: image folder not found")
    paths = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
    if not paths:
        raise InputError(f"{folder}: no image files ({', '.join(IMAGE_SUFFIXES)})")
    return [(p.stem, p) for p in paths]


def class_images(
    analysis: MDNetAnalysis, shape: tuple[int, int], rule: DropRule | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Class ids `(H, W)` uint8 at every pixel of an image of `shape`, sampled as corners are: the filter's
    verdict under `rule`, and the network's argmax (its segmentation)."""
    h, w = shape
    v, u = np.mgrid[0:h, 0:w]
    probs = analysis.class_probs_at(np.column_stack([u.ravel(), v.ravel()]))
    verdict = decided_class(probs, rule).astype(np.uint8).reshape(h, w)
    return verdict, probs.argmax(axis=1).astype(np.uint8).reshape(h, w)


def overlay(gray: np.ndarray, classes: np.ndarray, kept_uv: np.ndarray) -> np.ndarray:
    """The image tinted by class, with the kept corners as white dots ringed in black: `(H, W, 3)` BGR uint8."""
    bgr = np.repeat(gray[..., None].astype(np.float32), 3, axis=2)
    out = ((1 - TINT) * bgr + TINT * CLASS_COLOURS_BGR[classes]).clip(0, 255).astype(np.uint8)
    for u, v in np.rint(kept_uv).astype(int):
        cv2.circle(out, (int(u), int(v)), 3, (0, 0, 0), -1, cv2.LINE_AA)
        cv2.circle(out, (int(u), int(v)), 2, (255, 255, 255), -1, cv2.LINE_AA)
    return out


@dataclass
class ClassifyTotals:
    """Pixels per predicted class, FAST corners seen / kept, and the confusion when labels were given."""

    pixels: np.ndarray = field(default_factory=lambda: np.zeros(3, np.int64))
    corners: int = 0
    kept: int = 0
    confusion: np.ndarray | None = None  # of the filter's verdict
    confusion_argmax: np.ndarray | None = None  # of the network's argmax
    per_image: dict[str, dict] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)

    def summary_line(self, n_images: int) -> str:
        """The one-line summary printed at the end."""
        share = 100.0 * self.pixels / max(self.pixels.sum(), 1)
        classes = " / ".join(f"{c} {s:.1f} %" for c, s in zip(CLASS_NAMES, share, strict=True))
        kept = 100.0 * self.kept / max(self.corners, 1)
        line = f"{n_images} images: pixels {classes}; FAST corners kept as static {kept:.1f} % of {self.corners}"
        if self.confusion is not None:
            iou = iou_from_confusion(self.confusion)
            line += "; IoU " + " / ".join(f"{k} {v:.1f}" for k, v in iou.items())
        return line


def _label_image(labels_dir: Path, name: str, lut: np.ndarray | None, shape: tuple[int, int]) -> np.ndarray:
    path = labels_dir / f"{name}.png"
    ids = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if ids is None or ids.ndim != 2 or ids.shape != shape:
        raise InputError(f"{path}: missing, undecodable, or not a single-channel {shape} label image")
    ids = ids.astype(np.uint8)
    return ids if lut is None else lut[ids]


def classify_images(
    images: list[tuple[str, Path]],
    out_dir: str | Path,
    classifier: MDNetClassifier,
    config: FrontendConfig | None = None,
    labels_dir: str | Path | None = None,
    class_map: str | None = None,
    progress=None,
) -> ClassifyTotals:
    """Classify every `(name, path)` image and write its class image and overlay to `out_dir`, then
    `summary.json`. With `labels_dir`, `<labels_dir>/<name>.png` holds the true ids (mapped through the
    packaged `class_map`, or already motion ids when it is None) and the confusion is accumulated.

    An image that does not decode is skipped with a warning; a label image that is missing is an InputError.
    """
    config = config or FrontendConfig()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    lut = class_map_lut(class_map) if class_map else None
    totals = ClassifyTotals()
    if labels_dir is not None:
        totals.confusion, totals.confusion_argmax = np.zeros((3, 3), np.int64), np.zeros((3, 3), np.int64)
    for name, path in progress(images) if progress else images:
        try:
            gray = read_gray(path)
        except InputError as err:
            log.warning("%s; skipped", err)
            totals.skipped.append(name)
            continue
        analysis = classifier.analyse(gray)
        classes, argmax = class_images(analysis, gray.shape, config.filter.drop_rule)
        uv = config_corners(gray, config)
        keep, _ = apply_motion_filter(analysis.class_probs_at(uv), True, config.filter.drop_rule)
        cv2.imwrite(str(out_dir / f"{name}.png"), classes)
        cv2.imwrite(str(out_dir / f"{name}_overlay.png"), overlay(gray, classes, uv[keep]))
        counts = np.bincount(classes.ravel(), minlength=3)
        totals.pixels += counts
        totals.corners += len(uv)
        totals.kept += int(keep.sum())
        entry = {"pixel_share": (counts / counts.sum()).round(4).tolist(), "corners": len(uv), "kept": int(keep.sum())}
        if labels_dir is not None:
            truth = _label_image(Path(labels_dir), name, lut, gray.shape)
            conf = confusion(classes, truth)
            totals.confusion += conf
            totals.confusion_argmax += confusion(argmax, truth)
            entry["iou"] = {k: round(v, 2) for k, v in iou_from_confusion(conf).items()}
        totals.per_image[name] = entry
    shares = (totals.pixels / max(totals.pixels.sum(), 1)).round(4).tolist()
    summary = {
        "images": len(images) - len(totals.skipped),
        "skipped": totals.skipped,
        "pixel_share": dict(zip(CLASS_NAMES, shares, strict=True)),
        "corners": totals.corners,
        "corners_kept_share": round(totals.kept / max(totals.corners, 1), 4),
        "per_image": totals.per_image,
    }
    if totals.confusion is not None:
        assert totals.confusion_argmax is not None  # both are set together, with labels
        summary["iou"] = {k: round(v, 2) for k, v in iou_from_confusion(totals.confusion).items()}
        summary["confusion_true_by_predicted"] = totals.confusion.tolist()
        summary["iou_argmax"] = {k: round(v, 2) for k, v in iou_from_confusion(totals.confusion_argmax).items()}
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return totals

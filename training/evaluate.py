"""Scores of a trained MD-Net on held-out synthetic frames: per-class and mean IoU over pixels and over FAST
corners (with the trivial majority-class baseline), and the student-teacher descriptor cosine at FAST corners."""

from __future__ import annotations

import numpy as np
import torch

from mdvio.classes import CLASS_NAMES, NUM_CLASSES
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.fast import config_corners
from mdvio.frontend.mdnet import MDNet, cell_offset_px
from mdvio.frontend.sampling import sample_descriptors
from mdvio.training.data import Frame, to_tensor
from mdvio.training.hardnet import DENSE_OFFSET_PX, DENSE_STRIDE, HardNetDense
from mdvio.training.losses import upsample_logits
from mdvio.training.patches import strongest_corners

CORNERS_PER_FRAME = 300


@torch.no_grad()
def pixel_logits(net: MDNet, gray: np.ndarray) -> torch.Tensor:
    """Class logits `(3, H, W)` of an image at network resolution (up-sampled from the cells)."""
    logits, _ = net.eval().forward_logits(to_tensor(gray))
    return upsample_logits(logits, gray.shape)[0]


def labels_from_logits(logits: torch.Tensor, logit_bias: np.ndarray | None = None) -> np.ndarray:
    """Argmax classes `(H, W)` uint8 of logits `(3, H, W)`, plus `logit_bias (3,)` when given: a shift of the
    class priors, log w_j, is what a class-weighted loss learns."""
    if logit_bias is not None:
        logits = logits + torch.as_tensor(logit_bias, dtype=logits.dtype).view(-1, 1, 1)
    return logits.argmax(dim=0).numpy().astype(np.uint8)


def predict_labels(net: MDNet, gray: np.ndarray, logit_bias: np.ndarray | None = None) -> np.ndarray:
    """Per-pixel motion classes `(H, W)` uint8 of an image at network resolution (see `labels_from_logits`)."""
    return labels_from_logits(pixel_logits(net, gray), logit_bias)


def confusion(pred: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """`(3, 3)` counts [true, predicted] over labelled pixels."""
    keep = labels < NUM_CLASSES
    return np.bincount(labels[keep] * NUM_CLASSES + pred[keep], minlength=NUM_CLASSES**2).reshape(3, 3)


def iou_from_confusion(conf: np.ndarray) -> dict[str, float]:
    """Per-class IoU and their mean, in percent."""
    tp = np.diag(conf).astype(float)
    union = conf.sum(0) + conf.sum(1) - tp
    iou = np.where(union > 0, tp / np.maximum(union, 1), 0.0) * 100.0
    out = {name: float(v) for name, v in zip(CLASS_NAMES, iou, strict=True)}
    out["mean"] = float(iou.mean())
    return out


def recall_precision_from_confusion(conf: np.ndarray) -> dict[str, dict[str, float]]:
    """Per-class recall (share of the class's pixels found) and precision (share of its predictions right), in
    percent: where re-weighting moves an IoU, these say which way (more found, more false alarms)."""
    tp = np.diag(conf).astype(float)
    scores = {"recall": tp / np.maximum(conf.sum(1), 1), "precision": tp / np.maximum(conf.sum(0), 1)}
    return {k: {n: float(100.0 * x) for n, x in zip(CLASS_NAMES, v, strict=True)} for k, v in scores.items()}


def corner_pixels(gray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`(rows, cols)` of the corners the pipeline's FAST detector (its default settings) finds in `gray` (at
    network resolution; the pipeline detects at full size): the points the static-only filter decides on, far
    more often on class boundaries than pixels are."""
    cfg = FrontendConfig()
    uv = config_corners(gray, cfg)
    cols, rows = np.round(uv).astype(int).T
    return rows, cols


def corner_confusion(pred: np.ndarray, labels: np.ndarray, corners: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """`(3, 3)` counts [true, predicted] only at `corners` (`corner_pixels` of the frame)."""
    return confusion(pred[corners], labels[corners])


def segmentation_confusions(net: MDNet, frames: list[Frame]) -> tuple[np.ndarray, np.ndarray]:
    """`(3, 3)` counts [true, predicted] of `net` on `frames` (gray, labels at network resolution), over every
    pixel and over the FAST corners (see `corner_confusion`)."""
    pixel, corner = np.zeros((3, 3), np.int64), np.zeros((3, 3), np.int64)
    for gray, labels in frames:
        pred = predict_labels(net, gray)
        pixel += confusion(pred, labels)
        corner += corner_confusion(pred, labels, corner_pixels(gray))
    return pixel, corner


def segmentation_iou(net: MDNet, frames: list[Frame]) -> dict[str, float]:
    """Pixel IoU (percent) of `net` on `frames` (gray, labels at network resolution)."""
    return iou_from_confusion(segmentation_confusions(net, frames)[0])


def majority_iou(frames: list[Frame], majority: int) -> dict[str, float]:
    """IoU of the trivial classifier that answers `majority` everywhere (the bar a trained net must clear)."""
    zero = np.zeros((NUM_CLASSES, NUM_CLASSES), np.int64)
    conf = sum((confusion(np.full_like(lab, majority), lab) for _, lab in frames), zero)
    return iou_from_confusion(conf)


@torch.no_grad()
def corner_cosine(net: MDNet, teacher: HardNetDense, frames: list[Frame]) -> float:
    """Mean cosine between student and teacher descriptors at the strongest FAST corners of each frame."""
    net.eval()
    teacher.eval()
    cosines = []
    for gray, _ in frames:
        uv = strongest_corners(gray, CORNERS_PER_FRAME, border_px=8)
        if len(uv) == 0:
            continue
        x = to_tensor(gray)
        stride = net.config.desc_stride
        student = sample_descriptors(net.forward_logits(x)[1], uv, stride, cell_offset_px(stride))
        target = sample_descriptors(teacher(x), uv, DENSE_STRIDE, DENSE_OFFSET_PX)
        cosines.append((student * target).sum(dim=1).numpy())
    return float(np.concatenate(cosines).mean()) if cosines else float("nan")

"""Score several MD-Net weight files on one training run's held-out set and teacher (e.g. default vs quick).

Usage: python bench/train_compare_weights.py RUN_DIR WEIGHTS [WEIGHTS ...]
RUN_DIR is a `vio train --out` folder (its heldout.pt, trainset.pt and teacher.pth are used).
Prints held-out mean/per-class IoU (percent) and the student-teacher cosine at FAST corners.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from mdvio.frontend.weights import load_mdnet
from mdvio.training.data import PreparedSet
from mdvio.training.evaluate import corner_cosine, majority_iou, segmentation_iou
from mdvio.training.hardnet import load_hardnet


def _row(iou: dict[str, float]) -> str:
    return f"{iou['unstable']:8.1f} {iou['moving']:6.1f} {iou['static']:6.1f} {iou['mean']:5.1f}"


def main(argv: list[str]) -> None:
    """Evaluate every weights file given after the run folder."""
    torch.set_num_threads(2)
    run = Path(argv[0])
    heldout = PreparedSet.load(run / "heldout.pt")
    frames = list(zip(heldout.images, heldout.labels, strict=True))
    teacher = load_hardnet(run / "teacher.pth")
    majority = int(np.argmax(PreparedSet.load(run / "trainset.pt").class_counts()))
    base = majority_iou(frames, majority)
    print(f"{'weights':40s} unstable moving static  mean  cosine")
    print(f"{'majority class':40s} {_row(base)}")
    for path in argv[1:]:
        net = load_mdnet(path)
        iou = segmentation_iou(net, frames)
        cos = corner_cosine(net, teacher, frames)
        print(f"{path:40s} {_row(iou)} {cos:7.3f}")


if __name__ == "__main__":
    main(sys.argv[1:])

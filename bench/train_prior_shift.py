"""Is class re-weighting at convergence only a shift of the class priors? Held-out IoU of trained MD-Nets with
their logits shifted by `s * log(w)`, w_j = 1 / N_j the paper's class weights (from the run's training-set
class shares).

A loss weighted by w_j is minimised by p_w(j | x) proportional to w_j p(j | x): its logits are the plain
loss's plus log w_j. So a plain-loss net at s = +1 decides as a re-weighted one would, and a re-weighted net
at s = -1 as a plain one; where these pairs score alike, re-weighting changed the decision rule, not what the
network learnt. The IoU-best s says where each class's boundary should sit. Each run and shift is scored
twice: over every pixel, and at the corners the pipeline's FAST detector finds (what the static-only filter sees).

Usage: python bench/train_prior_shift.py RUN_DIR [RUN_DIR ...] [--shifts -1 -0.5 0 0.5 1]
A run folder holds `vio train`'s mdnet.pt, heldout.pt and report.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from mdvio.classes import CLASS_NAMES
from mdvio.frontend.mdnet import MDNet
from mdvio.frontend.weights import load_mdnet
from mdvio.training.data import Frame, PreparedSet
from mdvio.training.evaluate import (
    confusion,
    corner_confusion,
    corner_pixels,
    iou_from_confusion,
    labels_from_logits,
    pixel_logits,
    recall_precision_from_confusion,
)


def log_weights(run_dir: Path) -> np.ndarray:
    """The log w_j of the paper's re-weighting (up to a constant, which no argmax sees) from the run's class shares."""
    shares = np.asarray(json.loads((run_dir / "report.json").read_text())["evaluation"]["train_class_fraction"])
    return -np.log(shares)


def shifted_confusions(
    net: MDNet, frames: list[Frame], log_w: np.ndarray, shifts: list[float]
) -> list[tuple[np.ndarray, np.ndarray]]:
    """`(3, 3)` pixel and corner confusions of `net` on `frames` for each logit shift s (one net pass a frame)."""
    confs = [(np.zeros((3, 3), np.int64), np.zeros((3, 3), np.int64)) for _ in shifts]
    for gray, labels in frames:
        logits, corners = pixel_logits(net, gray), corner_pixels(gray)
        for (pixel, corner), s in zip(confs, shifts, strict=True):
            pred = labels_from_logits(logits, s * log_w)
            pixel += confusion(pred, labels)
            corner += corner_confusion(pred, labels, corners)
    return confs


def shifted_scores(run_dir: Path, shifts: list[float]) -> tuple[dict[str, list[tuple[float, dict, dict]]], list]:
    """`{"pixels" | "corners": [(s, IoU, recall/precision), ...]}` of the run's net on its held-out frames, and
    the labelled corners of each class (how many points a corner IoU rests on)."""
    heldout = PreparedSet.load(run_dir / "heldout.pt")
    frames = list(zip(heldout.images, heldout.labels, strict=True))
    confs = shifted_confusions(load_mdnet(run_dir / "mdnet.pt"), frames, log_weights(run_dir), shifts)
    scored = {}
    for k, where in enumerate(("pixels", "corners")):
        scored[where] = [
            (s, iou_from_confusion(c[k]), recall_precision_from_confusion(c[k]))
            for s, c in zip(shifts, confs, strict=True)
        ]
    return scored, confs[0][1].sum(1).tolist()  # a confusion's row sums count the labels, whatever the shift


def main() -> None:
    """Print one table row per run and shift, over the pixels and then over the FAST corners."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--shifts", nargs="+", type=float, default=[-1.0, -0.5, 0.0, 0.5, 1.0])
    args = parser.parse_args()
    torch.set_num_threads(2)
    scores = {run: shifted_scores(run, args.shifts) for run in args.runs}
    names = (*CLASS_NAMES, "mean")
    for where in ("pixels", "corners"):
        print(f"{where}: {'run':28s} {'s':>5s}  IoU {' / '.join(names)}   recall/precision of each class")
        for run, (by_where, _) in scores.items():
            for s, iou, rp in by_where[where]:
                ious = " / ".join(f"{iou[k]:4.1f}" for k in names)
                rec_prec = "  ".join(f"{rp['recall'][k]:4.1f}/{rp['precision'][k]:4.1f}" for k in CLASS_NAMES)
                print(f"{where}: {str(run)[-28:]:28s} {s:+5.1f}  {ious}   {rec_prec}")
    for run, (_, counts) in scores.items():
        print(f"{str(run)[-28:]}: held-out FAST corners {' / '.join(CLASS_NAMES)}: {counts}")


if __name__ == "__main__":
    main()

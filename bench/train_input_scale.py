"""Score MD-Net weights at several input scales: the network is fully convolutional, so the scale it runs at is a
deployment choice (`vio run` config `frontend.classification.input_scale`), not fixed by training.

Usage: python bench/train_input_scale.py WEIGHTS TEACHER [--config fine] [--scales 0.5 0.75]
At each scale: held-out IoU (per class and mean, percent) and the student-teacher cosine on the training config's
held-out streets rendered at that scale, and HPatches `v_churchill` mean matching accuracy at 3 px (pair 1-2 and
the mean over pairs 1-2..1-6) for MD-Net, its teacher (at the same scale), ORB and SIFT (full resolution).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import torch

from mdvio.frontend.weights import load_mdnet
from mdvio.shared_data import shared_data
from mdvio.training.config import CONFIGS, get_config
from mdvio.training.data import synthetic_frames
from mdvio.training.evaluate import corner_cosine, segmentation_iou
from mdvio.training.hardnet import load_hardnet
from mdvio.training.matching import sequence_accuracy

HPATCHES = Path(shared_data("acceptance", "hpatches_v_churchill"))


def score(net, teacher, cfg, scale: float) -> dict:
    """IoU, cosine and HPatches MMA of `net` run at `scale`."""
    net.config = replace(net.config, input_scale=scale)
    frames = synthetic_frames(list(cfg.heldout_sequences), cfg.heldout_frames_per_sequence, (scale,))
    row = {"input_scale": scale, "heldout_frames": len(frames)}
    row["iou"] = {k: round(v, 1) for k, v in segmentation_iou(net, frames).items()}
    row["cosine"] = round(corner_cosine(net, teacher, frames), 3)
    if HPATCHES.is_dir():
        for method, r in sequence_accuracy(HPATCHES, net, teacher).items():
            row[f"mma3_{method}"] = {"1-2": round(r["pairs"]["1-2"]["mma@3"], 1), "mean": round(r["mean"]["mma@3"], 1)}
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("weights", help="MD-Net weights file")
    parser.add_argument("teacher", help="its HardNet teacher (official checkpoint layout)")
    parser.add_argument("--config", default="fine", choices=sorted(CONFIGS), help="whose held-out streets")
    parser.add_argument("--scales", type=float, nargs="+", default=[0.5, 0.75])
    args = parser.parse_args()
    torch.set_num_threads(2)
    net, teacher = load_mdnet(args.weights), load_hardnet(args.teacher)
    for scale in args.scales:
        print(json.dumps(score(net, teacher, get_config(args.config), scale)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

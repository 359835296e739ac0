"""Paper Table II on synthetic data: MD-Net trained with and without class re-weighting on the same data and
teacher, per-class and mean held-out IoU.

Usage: python bench/train_reweight_ablation.py [--config quick|default] [--out /tmp/ablation]
The first run renders the data and trains the teacher; the second reuses them (same folder contents).
"""

from __future__ import annotations

import argparse
import shutil
from dataclasses import replace
from pathlib import Path

import torch

from frontend.train.config import CONFIGS, get_config
from frontend.train.pipeline import run_training

SHARED = ("teacher.pth", "trainset.pt", "heldout.pt")


def main() -> None:
    """Train both variants and print the IoU table (percent)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", choices=sorted(CONFIGS), default="quick")
    parser.add_argument("--out", default="/tmp/mdvio_ablation")
    args = parser.parse_args()
    torch.set_num_threads(2)
    out = Path(args.out)
    cfg = get_config(args.config)
    rows = {}
    for name, reweight in (("re-weighted", True), ("w/o re-weighting", False)):
        run_dir = out / ("reweighted" if reweight else "plain")
        run_dir.mkdir(parents=True, exist_ok=True)
        for f in SHARED:  # same data and teacher for both rows
            if (out / "reweighted" / f).is_file() and not (run_dir / f).is_file():
                shutil.copy(out / "reweighted" / f, run_dir / f)
        report = run_training(replace(cfg, reweight=reweight), run_dir, hpatches=None)
        rows[name] = report["evaluation"]["heldout_iou"]
    print(f"{'':18s} unstable  moving  static   mean")
    for name, iou in rows.items():
        print(f"{name:18s} {iou['unstable']:8.1f} {iou['moving']:7.1f} {iou['static']:7.1f} {iou['mean']:6.1f}")


if __name__ == "__main__":
    main()

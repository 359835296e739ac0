"""Paper Table II on synthetic data: MD-Net trained with and without class re-weighting on the same data and
teacher, per-class and mean held-out IoU and the student-teacher cosine.

Three rows: the paper's weights (summing to 1, so they also shrink L_M against L_D), the same weights scaled to
a mean of 1 per pixel (class balance alone, at the plain loss's scale), and plain cross-entropy.

Usage: python bench/train_reweight_ablation.py [--config quick|hires|...] [--seed N] [--out /tmp/ablation]
       [--rows paper unit-mean plain] [--max-minutes M]
The first row renders the data and trains the teacher; the others reuse them (hard links, same bytes).
"""

from __future__ import annotations

import argparse
import os
import shutil
from dataclasses import replace
from pathlib import Path

import torch

from frontend.train.config import CONFIGS, get_config
from frontend.train.pipeline import run_training

SHARED = ("teacher.pth", "trainset.pt", "heldout.pt")
ROWS = {
    "paper": {"reweight": True, "reweight_scale": "paper"},
    "unit-mean": {"reweight": True, "reweight_scale": "unit-mean"},
    "plain": {"reweight": False},
}


def _share(source: Path, run_dir: Path) -> None:
    """The first row's data and teacher in `run_dir` (a hard link where the file system allows)."""
    for name in SHARED:
        if (source / name).is_file() and not (run_dir / name).is_file():
            try:
                os.link(source / name, run_dir / name)
            except OSError:
                shutil.copy(source / name, run_dir / name)


def main() -> None:
    """Train the chosen rows and print the table (IoU in percent)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", choices=sorted(CONFIGS), default="quick")
    parser.add_argument("--seed", type=int, default=None, help="seed of model init and batch sampling")
    parser.add_argument("--rows", nargs="+", choices=sorted(ROWS), default=list(ROWS))
    parser.add_argument("--max-minutes", type=float, default=None, help="the student's clock cap (default: config's)")
    parser.add_argument("--out", default="/tmp/mdvio_ablation")
    args = parser.parse_args()
    torch.set_num_threads(2)
    out = Path(args.out)
    cfg = get_config(args.config)
    cfg = replace(cfg, **{k: v for k, v in (("seed", args.seed), ("max_minutes", args.max_minutes)) if v is not None})
    results = {}
    for row in args.rows:
        run_dir = out / row
        run_dir.mkdir(parents=True, exist_ok=True)
        _share(out / args.rows[0], run_dir)  # same data and teacher for every row
        report = run_training(replace(cfg, **ROWS[row]), run_dir, hpatches=None)
        results[row] = report["evaluation"]
    print(f"{'':10s} IoU unstable / moving / static / mean   cosine   recall (u/m/s)      precision (u/m/s)")
    for row, ev in results.items():
        iou, rec, prec = ev["heldout_iou"], ev["heldout_recall"], ev["heldout_precision"]
        print(
            f"{row:10s} {iou['unstable']:5.1f} / {iou['moving']:4.1f} / {iou['static']:4.1f} / {iou['mean']:4.1f}"
            f"   {ev['heldout_corner_cosine']:.3f}   {_triple(rec)}   {_triple(prec)}"
        )


def _triple(per_class: dict[str, float]) -> str:
    return " / ".join(f"{per_class[k]:4.1f}" for k in ("unstable", "moving", "static"))


if __name__ == "__main__":
    main()

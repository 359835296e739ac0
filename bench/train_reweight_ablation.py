"""Paper Table II on synthetic data: MD-Net trained with and without class re-weighting on the same data and
teacher, per-class and mean held-out IoU and the student-teacher cosine.

Four rows: the paper's weights (summing to 1, so they also shrink L_M against L_D), the same weights scaled to
a mean of 1 per pixel (class balance alone, at the plain loss's scale), their square root (w_j ~ N_j^-1/2,
summing to 1: half the paper's log prior), and plain cross-entropy.

Usage: python bench/train_reweight_ablation.py [--config quick|hires|...] [--seed N] [--out /tmp/ablation]
       [--rows paper unit-mean sqrt plain] [--max-minutes M] [--worlds quiet static | canyon] [--heldout-sequences N]
       [--train-sequences N] [--teacher runs/hires1/teacher.pth]
The first row renders the data and trains the teacher (unless `--teacher` names one); the others reuse them (hard
links, same bytes). `--worlds` trains and evaluates on other world presets than the config's, cycled over the same
seeds and motion styles: `quiet static` makes movers ~3 % of the pixels, the paper's smallest class's share;
`canyon` makes the sky (unstable) ~3 % and movers ~28 %, the paper's Table II proportions class by class.
`--train-sequences` trains on fewer (or more) streets than the config's, for a held-out score limited by how
much the net has seen (as the paper's Cityscapes validation IoU of ~75 is) rather than by its training.
"""

from __future__ import annotations

import argparse
import os
import shutil
from dataclasses import replace
from pathlib import Path

import torch

from mdvio.datasets.synthetic.world import PRESETS as WORLD_PRESETS
from mdvio.training.config import CONFIGS, TrainConfig, get_config, override
from mdvio.training.pipeline import run_training
from mdvio.training.synthetic_source import SequenceSpec

SHARED = ("teacher.pth", "trainset.pt", "heldout.pt")
ROWS = {
    "paper": {"reweight": True, "reweight_scale": "paper"},
    "unit-mean": {"reweight": True, "reweight_scale": "unit-mean"},
    "sqrt": {"reweight": True, "reweight_scale": "paper", "reweight_power": 0.5},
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


def _on_worlds(specs: tuple[SequenceSpec, ...], worlds: list[str], n: int) -> tuple[SequenceSpec, ...]:
    """`n` sequences like `specs` (its seeds counted on past its end, styles and lengths cycled) on `worlds`."""
    first = specs[0].seed
    return tuple(replace(specs[i % len(specs)], world=worlds[i % len(worlds)], seed=first + i) for i in range(n))


def _with_worlds(
    cfg: TrainConfig, worlds: list[str] | None, n_heldout: int | None, n_train: int | None = None
) -> TrainConfig:
    """`cfg` with `n_train` training and `n_heldout` held-out student streets on `worlds` (None: the config's);
    the teacher's data unchanged."""
    if worlds is None and n_heldout is None and n_train is None:
        return cfg
    worlds_train = worlds or [s.world for s in cfg.sequences]
    worlds_heldout = worlds or [s.world for s in cfg.heldout_sequences]
    return replace(
        cfg,
        sequences=_on_worlds(cfg.sequences, worlds_train, n_train or len(cfg.sequences)),
        heldout_sequences=_on_worlds(cfg.heldout_sequences, worlds_heldout, n_heldout or len(cfg.heldout_sequences)),
    )


def main() -> None:
    """Train the chosen rows and print the table (IoU in percent)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", choices=sorted(CONFIGS), default="quick")
    parser.add_argument("--seed", type=int, default=None, help="seed of model init and batch sampling")
    parser.add_argument("--rows", nargs="+", choices=sorted(ROWS), default=list(ROWS))
    parser.add_argument("--max-minutes", type=float, default=None, help="the student's clock cap (default: config's)")
    parser.add_argument("--worlds", nargs="+", choices=WORLD_PRESETS, default=None, help="student data worlds")
    parser.add_argument("--heldout-sequences", type=int, default=None, help="held-out streets (default: config's)")
    parser.add_argument("--train-sequences", type=int, default=None, help="training streets (default: config's)")
    parser.add_argument("--teacher", default=None, help="HardNet checkpoint to distil (default: train one)")
    parser.add_argument("--out", default="/tmp/mdvio_ablation")
    args = parser.parse_args()
    torch.set_num_threads(2)
    out = Path(args.out)
    cfg = _with_worlds(get_config(args.config), args.worlds, args.heldout_sequences, args.train_sequences)
    cfg = override(cfg, seed=args.seed, max_minutes=args.max_minutes)
    results = {}
    for row in args.rows:
        run_dir = out / row
        run_dir.mkdir(parents=True, exist_ok=True)
        _share(out / args.rows[0], run_dir)  # same data and teacher for every row
        report = run_training(replace(cfg, **ROWS[row]), run_dir, teacher_path=args.teacher, hpatches=None)
        results[row] = report["evaluation"]
    print(
        f"{'':10s} IoU unstable / moving / static / mean   cosine   recall (u/m/s)      precision (u/m/s)"
        "    corner IoU (u/m/s/mean)"
    )
    for row, ev in results.items():
        iou, rec, prec = ev["heldout_iou"], ev["heldout_recall"], ev["heldout_precision"]
        print(
            f"{row:10s} {_classes(iou, True)}   {ev['heldout_corner_cosine']:.3f}   {_classes(rec)}   {_classes(prec)}"
            f"   {_classes(ev['heldout_corner_iou'], True)}"
        )


def _classes(per_class: dict[str, float], with_mean: bool = False) -> str:
    keys = ("unstable", "moving", "static", "mean") if with_mean else ("unstable", "moving", "static")
    return " / ".join(f"{per_class[k]:4.1f}" for k in keys)


if __name__ == "__main__":
    main()

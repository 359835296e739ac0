"""`vio train-teacher`: train the HardNet teacher on patch pairs mined from synthetic view pairs."""

from __future__ import annotations

import argparse
import json

from mdvio.training.config import CONFIGS, get_config, override

HELP = "Train HardNet on synthetic 32x32 patch pairs (hardest-in-batch triplet loss), saved in the official layout."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio train-teacher`."""
    parser.add_argument("--config", choices=sorted(CONFIGS), default="default", help="named configuration")
    parser.add_argument("--steps", type=int, default=None, help="optimisation steps")
    parser.add_argument("--batch-size", type=int, default=None, help="patch pairs per batch")
    parser.add_argument("--lr", type=float, default=None, help="Adam learning rate")
    parser.add_argument("--seed", type=int, default=None, help="seed of mining and training")
    parser.add_argument("--max-minutes", type=float, default=None, help="wall-clock cap on the optimisation")
    parser.add_argument("--device", choices=("cpu", "cuda"), default="cpu", help="torch device")
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    parser.add_argument("--out", default="runs/teacher.pth", help="checkpoint path (default runs/teacher.pth)")


def run(args: argparse.Namespace) -> int:
    """Mine pairs, train, save the checkpoint and print the held-out retrieval accuracy."""
    # torch loads only when training runs, so every other `vio` command starts fast
    from mdvio.training.pipeline import teacher_scale, torch_threads
    from mdvio.training.teacher_train import train_teacher

    torch_threads(args.threads)
    base = get_config(args.config)
    cfg = override(
        base.teacher,
        steps=args.steps,
        batch_size=args.batch_size,
        lr=args.lr,
        seed=args.seed,
        max_minutes=args.max_minutes,
    )
    res = train_teacher(cfg, teacher_scale(base), args.out, args.device)  # the flags leave the scale
    summary = {
        "out": args.out,
        "train_pairs": res.n_train_pairs,
        "loss_first": res.losses[0] if res.losses else None,
        "loss_last": res.losses[-1] if res.losses else None,
        "steps": len(res.losses),
        "heldout_pair_accuracy_init": res.heldout_accuracy_init,
        "heldout_pair_accuracy": res.heldout_accuracy,
        "wall_s": res.wall_s,
    }
    print(json.dumps(summary, indent=2))
    return 0

"""`vio train`: train MD-Net (motion attributes + descriptors distilled from a HardNet teacher) and evaluate it."""

from __future__ import annotations

import argparse
import json

from mdvio.training.config import CONFIGS, TrainConfig, get_config, override

HELP = (
    "Train MD-Net on real (CamVid, Cityscapes layouts) and synthetic streets, distilling a HardNet teacher; "
    "data-parallel under `torchrun --nproc_per_node N -m mdvio.vio.cli train ...`."
)
DEFAULT_HPATCHES = "../shared/data/acceptance/hpatches_v_churchill"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio train` (every schedule value of the named config can be overridden)."""
    parser.add_argument(
        "--config", choices=sorted(CONFIGS), default="street", help="named configuration (street: the shipped default)"
    )
    parser.add_argument(
        "--data", action="append", default=None, help="labelled folder (CamVid list files, Cityscapes, EuRoC+labels)"
    )
    parser.add_argument("--heldout-data", action="append", default=None, help="labelled folder scored on its val split")
    parser.add_argument("--teacher", default=None, help="HardNet checkpoint (official layout); default: train one")
    parser.add_argument("--no-reweight", action="store_true", help="plain cross-entropy (paper Table II ablation)")
    parser.add_argument(
        "--reweight-scale",
        choices=("paper", "unit-mean"),
        default=None,
        help="class weights summing to 1 (paper) or averaging 1 per pixel (the plain loss's scale)",
    )
    parser.add_argument(
        "--reweight-power", type=float, default=None, help="w_j ~ N_j^-p (paper: 1; 0.5 its square root)"
    )
    parser.add_argument("--epochs", type=int, default=None, help="E, epochs of the schedule")
    parser.add_argument("--batches-per-epoch", type=int, default=None, help="batches per epoch")
    parser.add_argument("--batch-size", type=int, default=None, help="images per batch (paper: 16)")
    parser.add_argument("--lr", type=float, default=None, help="initial learning rate l_0 (paper: 0.01)")
    parser.add_argument("--max-minutes", type=float, default=None, help="stop after the epoch that would overrun")
    parser.add_argument("--device", choices=("cpu", "cuda"), default="cpu", help="torch device")
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    parser.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    parser.add_argument("--eval-only", action="store_true", help="re-run the evaluation of OUT/mdnet.pt")
    parser.add_argument("--hpatches", default=DEFAULT_HPATCHES, help="HPatches-format folder for matching accuracy")
    parser.add_argument("--out", default="runs/train", help="output folder (default runs/train)")
    parser.add_argument("--seed", type=int, default=None, help="seed of model init and batch sampling")


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    """The named configuration with every flag given on the command line put in."""
    return override(
        get_config(args.config),
        epochs=args.epochs,
        batches_per_epoch=args.batches_per_epoch,
        batch_size=args.batch_size,
        lr0=args.lr,
        max_minutes=args.max_minutes,
        seed=args.seed,
        reweight=False if args.no_reweight else None,
        reweight_scale=args.reweight_scale,
        reweight_power=args.reweight_power,
        extra_data=tuple(args.data) if args.data else None,
        heldout_data=tuple(args.heldout_data) if args.heldout_data else None,
    )


def run(args: argparse.Namespace) -> int:
    """Build the configuration from the flags and run the training pipeline."""
    # torch loads only when training runs, so every other `vio` command starts fast
    from mdvio.training.distributed import finish, init_from_environment
    from mdvio.training.pipeline import run_training, torch_threads

    torch_threads(args.threads)
    cfg = config_from_args(args)
    rank, device = init_from_environment(args.device)  # torchrun: one process per GPU (gloo on CPU)
    try:
        report = run_training(cfg, args.out, args.teacher, device, args.resume, args.eval_only, args.hpatches or None)
    finally:
        finish()
    if rank.is_main:
        print(json.dumps(report["evaluation"], indent=2))
    return 0

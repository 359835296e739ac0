"""`vio ablate`: motion filter on/off and descriptor baselines on one sequence, scored, in one table."""

from __future__ import annotations

import argparse

HELP = "Run the motion-filter / descriptor ablation on a sequence and write ablation.md, .json and .png."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio ablate`."""
    parser.add_argument("--sequence", required=True, help="EuRoC/ASL folder (real or from `vio synth`)")
    parser.add_argument("--gt", default=None, help="ground-truth trajectory (default: the sequence's own)")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--config", default=None, help="YAML overrides of the built-in configuration")
    parser.add_argument(
        "--classifier",
        choices=("mdnet", "oracle", "motion-oracle"),
        default=None,
        help="corner classifier (default: config; oracle = synthetic label images)",
    )
    parser.add_argument("--weights", default=None, help="MD-Net weights file (default: the packaged one)")
    parser.add_argument("--align", choices=("se3", "sim3", "posyaw"), default="se3", help="alignment for ATE")
    parser.add_argument(
        "--variants",
        default=None,
        help="comma-separated <descriptor>-<judge>: descriptor mdnet | orb | freak, judge on | off | looks | geometry"
        " | both | oracle (default: mdnet-off,mdnet-looks,mdnet-geometry,mdnet-both,mdnet-oracle,orb-on,freak-on;"
        " oracle only where the sequence has moving_now labels)",
    )
    parser.add_argument(
        "--workers", type=int, default=0, help="variants in parallel worker processes, as `vio batch` (0: in turn here)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    """Run the variants, print the table and where the files are."""
    from mdvio.datasets.euroc.reader import open_euroc
    from mdvio.eval.trajectory import Trajectory
    from mdvio.eval.trajectory_io import read_trajectory
    from mdvio.vio.config import load_config
    from mdvio.vio.studies.ablation import default_variants, format_markdown, parse_variant, run_ablation
    from mdvio.vio.studies.executors import Executor, InlineExecutor, LocalExecutor

    config = load_config(args.config)
    if args.classifier:
        config.frontend.classification.classifier = args.classifier
    if args.weights:
        config.frontend.classification.weights = args.weights
    config.run.progress = not args.no_progress
    variants = (
        tuple(parse_variant(k.strip()) for k in args.variants.split(","))
        if args.variants
        else default_variants(args.sequence)
    )
    gt: Trajectory | None
    if args.gt:
        gt = read_trajectory(args.gt)
    else:
        truth = open_euroc(args.sequence).groundtruth
        gt = None if truth is None else Trajectory.from_T(truth.t_ns * 1e-9, truth.T_W_B)
    executor: Executor = LocalExecutor(args.workers) if args.workers > 0 else InlineExecutor()
    rows = run_ablation(args.sequence, args.out, config, gt, variants, args.align, executor)
    print(format_markdown(rows, args.sequence, args.align))
    print(f"wrote {args.out}/ablation.md, ablation.json, ablation.png")
    return 0

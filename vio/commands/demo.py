"""`vio demo`: the main job on a built-in default, so a fresh install shows a result with no data at hand."""

from __future__ import annotations

import argparse

from eval.example import make_example
from vio.commands import eval as eval_command

HELP = "Run the main job on a built-in default example and print the ATE and where the plots are."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio demo`."""
    parser.add_argument("--out", default="demo_out", help="output folder (default: demo_out)")
    parser.add_argument("--seed", type=int, default=7, help="random seed of the example (default: 7)")


def run(args: argparse.Namespace) -> int:
    """Make the example trajectories, then evaluate them as `vio eval --align posyaw --out` would."""
    gt_path, est_path = make_example(args.out, seed=args.seed)
    print(f"example ground truth: {gt_path}\nexample estimate:     {est_path}")
    parser = argparse.ArgumentParser()
    eval_command.add_arguments(parser)
    eval_args = parser.parse_args(
        ["--gt", str(gt_path), "--est", str(est_path), "--align", "posyaw", "--out", str(args.out)]
    )
    return eval_command.run(eval_args)

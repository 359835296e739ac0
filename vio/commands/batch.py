"""`vio batch`: every sequence under a folder x every variant, run and scored, in one resumable results table."""

from __future__ import annotations

import argparse
from pathlib import Path

from mdvio.errors import InputError

HELP = (
    "Run every sequence under a folder (or in a list file) with every variant; writes DIR/results.csv, .md, .json "
    "and plots, and continues an interrupted batch."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio batch`."""
    parser.add_argument(
        "--dataset",
        required=True,
        help="folder searched for sequences (EuRoC folders holding mav0/, track replay CSVs), one sequence, "
        "or a list file (.txt, one path a line)",
    )
    parser.add_argument("--out", required=True, help="output folder: results.* and runs/<sequence>/<variant>/")
    parser.add_argument(
        "--variants",
        default="mdnet-on,mdnet-off,orb-on",
        help="comma-separated <descriptor>-<on|off> keys (default: mdnet-on,mdnet-off,orb-on)",
    )
    parser.add_argument("--config", default=None, help="YAML overrides of the built-in configuration (every run)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    where.add_argument(
        "--ray", default=None, metavar="ADDRESS", help="run the pairs as Ray tasks on this cluster (`local`: start one)"
    )
    parser.add_argument(
        "--threads", type=int, default=None, help="compute threads per run (default: the cores shared by the workers)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Find the sequences, run the pairs not finished yet, print the ATE table and where the files are."""
    from mdvio.vio.config import load_config
    from mdvio.vio.studies.batch import run_batch
    from mdvio.vio.studies.executors import Executor, LocalExecutor, RayExecutor
    from mdvio.vio.studies.sequences import discover_sequences
    from mdvio.vio.studies.variants import parse_variants

    if args.threads is not None and args.threads < 1:
        raise InputError(f"--threads {args.threads}: needs at least 1")
    variants = parse_variants(args.variants)
    config = load_config(args.config)
    sequences = discover_sequences(args.dataset)
    executor: Executor
    if args.ray:
        executor = RayExecutor(args.ray, args.threads or 1)
        where = {"kind": "ray", "address": args.ray, "threads_per_run": executor.threads}
    else:
        executor = LocalExecutor(args.workers, args.threads)
        where = {"kind": "local", "workers": executor.workers, "threads_per_run": executor.threads}
    header = {"executor": where, "config_file": args.config}
    outcome = run_batch(sequences, variants, Path(args.out), config, executor, not args.quiet, header)
    out = Path(args.out)
    failed = [r for r in outcome.rows if r["status"] != "ok"]
    print(f"{len(outcome.rows)} runs ({outcome.reused} already finished, {outcome.ran} run now), {len(failed)} failed")
    for row in failed:
        print(f"  {row['sequence']} {row['variant']}: {row['status']}: {row['error']}")
    print(f"results: {out / 'results.md'}, results.csv, results.json, results_ate.png, results_trajectories.png")
    return 0 if not failed else 1

"""`vio run`: estimate the trajectory of a recorded sequence (for now: a feature-track replay CSV)."""

from __future__ import annotations

import argparse
from pathlib import Path

from vio.errors import MdvioError

HELP = "Run visual-inertial odometry on a sequence; writes DIR/trajectory.txt (TUM) and DIR/report.json."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio run`."""
    parser.add_argument("--sequence", required=True, help="feature-track replay CSV (e.g. eqvio_processed_30s.csv)")
    parser.add_argument("--out", required=True, help="output folder for trajectory.txt and report.json")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Dispatch on the input kind and run the matching pipeline."""
    sequence = Path(args.sequence)
    if sequence.is_dir():
        raise MdvioError(f"{sequence}: image sequences need the frontend, which `vio run` does not have yet")
    if not sequence.exists():
        raise MdvioError(f"{sequence}: no such file")
    from vio.run_tracks import run_track_file  # heavy imports (gtsam) only when running

    report = run_track_file(sequence, args.out, progress=not args.quiet)
    backend = report["backend"]
    print(
        f"{report['poses_written']} poses -> {Path(args.out) / 'trajectory.txt'}; init {backend['init_mode']} "
        f"at {backend['init_t_s']} s, {backend['keyframes']} keyframes, backend {backend['backend_ms_median']} ms "
        f"median, {backend['resets']} resets"
    )
    return 0

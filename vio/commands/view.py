"""`vio view`: a finished run (or a `vio batch` folder) as a Rerun recording, opened in the viewer or saved."""

from __future__ import annotations

import argparse
from pathlib import Path

from mdvio.errors import InputError

HELP = "Show a finished run (or a `vio batch` folder) in the Rerun viewer, or save it as an .rrd (needs mdvio[viz])."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio view`."""
    parser.add_argument("run_dir", metavar="RUN_DIR", help="a `vio run --out` folder, or a `vio batch --out` folder")
    parser.add_argument(
        "--sequence", default=None, help="the run's recording: its images, each pose at its frame, the ground truth"
    )
    parser.add_argument("--rrd", default=None, help="save the recording to this file instead of opening a viewer")
    parser.add_argument(
        "--view", nargs="?", const="spawn", default=None, metavar="ADDRESS", help="the viewer (default: spawn one)"
    )
    parser.add_argument("--max-frames", type=int, default=None, help="with --sequence: the first this many frames")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing --rrd file")


def run(args: argparse.Namespace) -> int:
    """Read the run, write its records, say where they went."""
    from mdvio.vio.viewer.finished_run import batch_records, is_batch_folder, run_records
    from mdvio.vio.viewer.run_view import open_view

    folder = Path(args.run_dir)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder")
    batch = is_batch_folder(folder)
    if batch and args.sequence:
        raise InputError("--sequence shows one run's images; a batch folder holds many runs")
    seq = None
    if args.sequence:
        from mdvio.datasets.open_sequence import open_sequence

        if not Path(args.sequence).exists():
            raise InputError(f"--sequence {args.sequence}: no such file or folder")
        seq = open_sequence(args.sequence)
    rrd = Path(args.rrd) if args.rrd else None
    view = open_view(rrd, None, args.view or (None if rrd else "spawn"), folder.name, args.overwrite)
    assert view is not None  # a viewer or a file is always asked for
    n = 0
    try:
        for item in batch_records(folder) if batch else run_records(folder, seq, args.max_frames):
            view.put(item)
            n += 1
    finally:
        view.close()
    if view.error:
        raise InputError(f"the recording could not be written: {view.error}")
    print(f"vio view: {n} records of {folder}" + (f" -> {rrd}" if rrd else " -> the viewer"))
    return 0

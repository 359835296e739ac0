"""`vio eval`: score an estimated trajectory against ground truth (ATE, RPE, final drift), evo-compatible."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mdvio.errors import InputError
from mdvio.eval.align import ALIGN_MODES
from mdvio.eval.evaluate import compare
from mdvio.eval.report import format_table, json_safe
from mdvio.eval.trajectory import Trajectory
from mdvio.eval.trajectory_io import FORMATS, read_trajectory

HELP = "Evaluate a trajectory against ground truth (TUM, EuRoC CSV, KITTI, RTK lat/lon/alt or x/y/z CSV)."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio eval` (evo-like)."""
    parser.add_argument("--gt", required=True, help="ground-truth trajectory file, or a ROS bag (with --gt-topic)")
    parser.add_argument(
        "--gt-topic", default=None, help="pose topic of a --gt bag (PoseStamped, TransformStamped, Odometry)"
    )
    parser.add_argument("--est", required=True, help="estimated trajectory file (e.g. trajectory.txt, TUM)")
    parser.add_argument("--align", choices=ALIGN_MODES, default="se3", help="alignment (default: se3)")
    parser.add_argument("--n-align", type=int, default=None, help="align on the first N pairs only (default: all)")
    parser.add_argument("--max-dt", type=float, default=0.01, help="association tolerance, s (default: 0.01)")
    parser.add_argument("--gt-format", choices=FORMATS, default="auto", help="ground-truth format (default: auto)")
    parser.add_argument("--est-format", choices=FORMATS, default="auto", help="estimate format (default: auto)")
    parser.add_argument("--gt-times", default=None, help="times file for KITTI ground truth (one time per line, s)")
    parser.add_argument("--est-times", default=None, help="times file for a KITTI estimate")
    parser.add_argument("--time-unit", choices=("auto", "s", "ns"), default="auto", help="timestamp unit")
    parser.add_argument("--rpe-delta", type=float, default=1.0, help="RPE pair spacing (default: 1)")
    parser.add_argument("--rpe-unit", choices=("frames", "m"), default="frames", help="unit of --rpe-delta")
    parser.add_argument("--out", default=None, help="folder for eval.json and PNG plots")
    parser.add_argument("--json", action="store_true", help="print the result as JSON instead of a table")


def _read_groundtruth(args: argparse.Namespace) -> Trajectory:
    """`--gt` as a trajectory file, or the pose topic of a bag (as evo's `--gt_topic` reads it)."""
    from mdvio.datasets.rosbag.recording import is_bag

    if is_bag(args.gt):
        from mdvio.datasets.rosbag.poses import read_bag_poses

        t_ns, T_W_B = read_bag_poses(args.gt, args.gt_topic)
        return Trajectory.from_T(t_ns * 1e-9, T_W_B)
    if args.gt_topic is not None:
        raise InputError(f"--gt-topic {args.gt_topic}: --gt {args.gt} is not a bag (.bag, .mcap, ROS 2 folder)")
    return read_trajectory(args.gt, args.gt_format, args.gt_times, args.time_unit)


def run(args: argparse.Namespace) -> int:
    """Read both trajectories, compare them, print and optionally save the result."""
    gt = _read_groundtruth(args)
    est = read_trajectory(args.est, args.est_format, args.est_times, args.time_unit)
    cmp = compare(gt, est, args.align, args.n_align, args.max_dt, args.rpe_delta, args.rpe_unit)
    summary = dict(cmp.summary, gt=str(args.gt), est=str(args.est))
    if args.out:
        from mdvio.eval.plots import write_plots  # matplotlib only when plots are asked for

        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise InputError(f"{out}: --out is a file; it names the folder for eval.json and the plots")
        try:
            out.mkdir(parents=True, exist_ok=True)
            (out / "eval.json").write_text(json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n")
        except OSError as err:
            raise InputError(f"{out}: cannot write eval.json ({err.strerror})") from err
        summary["plots"] = [str(p) for p in write_plots(cmp, out)]
    print(json.dumps(json_safe(summary), indent=2, allow_nan=False) if args.json else format_table(summary))
    if args.out and not args.json:
        print(f"wrote {Path(args.out) / 'eval.json'} and plots: {', '.join(summary['plots'])}")
    return 0

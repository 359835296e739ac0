"""`vio run`: estimate the trajectory of a recorded sequence (EuRoC/ASL folder, or a feature-track replay CSV)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mdvio.errors import MdvioError

HELP = "Run visual-inertial odometry on a sequence; writes DIR/trajectory.txt (TUM) and DIR/report.json."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio run`."""
    parser.add_argument(
        "--sequence", required=True, help="EuRoC/ASL folder (real or from `vio synth`), or a feature-track replay CSV"
    )
    parser.add_argument("--out", required=True, help="output folder for trajectory.txt and report.json")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the results in a non-empty --out (default: refuse)"
    )
    parser.add_argument("--config", default=None, help="YAML overrides of the built-in configuration")
    parser.add_argument(
        "--motion-filter", choices=("on", "off"), default=None, help="keep only corners classified static (default: on)"
    )
    parser.add_argument(
        "--descriptor",
        choices=("mdnet", "orb", "freak", "none"),
        default=None,
        help="descriptor verifying tracks (default: mdnet)",
    )
    parser.add_argument(
        "--classifier",
        choices=("mdnet", "oracle", "none"),
        default=None,
        help="corner classifier (default: mdnet; oracle reads synthetic label images)",
    )
    parser.add_argument("--weights", default=None, help="MD-Net weights file (default: the packaged one)")
    parser.add_argument("--max-frames", type=int, default=None, help="stop after this many camera frames")
    parser.add_argument(
        "--stereo", action="store_true", help="also use the right camera (EuRoC cam1): stereo matches give depth"
    )
    parser.add_argument("--plot", action="store_true", help="write DIR/trajectory.png (with ground truth if any)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _config(args: argparse.Namespace):
    from mdvio.vio.config import load_config

    config = load_config(args.config)
    if args.motion_filter is not None:
        config.frontend.motion_filter = args.motion_filter == "on"
    if args.descriptor is not None:
        config.frontend.descriptor = args.descriptor
    for key in ("classifier", "weights", "max_frames"):
        if getattr(args, key) is not None:
            setattr(config.run, key, getattr(args, key))
    config.run.stereo = config.run.stereo or args.stereo
    config.run.progress = not args.quiet
    return config


def run(args: argparse.Namespace) -> int:
    """Dispatch on the input kind and run the matching pipeline."""
    sequence, out = Path(args.sequence), Path(args.out)
    if not sequence.exists():
        raise MdvioError(f"{sequence}: no such file or folder")
    config = _config(args)
    from mdvio.vio.output_folder import staged_output
    from mdvio.vio.run_input import run_input

    with staged_output(out, args.overwrite) as staging:
        report = run_input(sequence, staging, config, args.plot)
    backend = report["backend"]
    print(
        f"{report['poses_written']} poses -> {out / 'trajectory.txt'} ({report['smoothed_poses_written']} smoothed "
        f"keyframes -> trajectory_smoothed.txt); init {backend['init_mode']} "
        f"at {backend['init_t_s']} s, {backend['keyframes']} keyframes, backend {backend['backend_ms_median']} ms "
        f"median, {backend['resets']} resets"
        + (f", real-time factor {report['realtime_factor']}" if "realtime_factor" in report else "")
    )
    for key, what in (("eval", "ATE RMSE vs the sequence's ground truth"), ("eval_smoothed", "  smoothed keyframes")):
        score = report.get(key) or {}
        if "se3" in score:
            print(f"{what}: {score['se3']['ate_rmse_m']:.4f} m (se3), {score['posyaw']['ate_rmse_m']:.4f} m (posyaw)")
    if args.plot:
        print(f"plot: {out / 'trajectory.png'}")
    return 0

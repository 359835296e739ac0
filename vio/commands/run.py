"""`vio run`: estimate the trajectory of a recorded sequence (EuRoC/ASL folder, ROS bag, or a track replay CSV)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mdvio.errors import InvalidValueError, MdvioError
from mdvio.frontend.config import CLASSIFIERS, DESCRIPTORS

HELP = "Run visual-inertial odometry on a sequence; writes DIR/trajectory.txt (TUM) and DIR/report.json."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio run`."""
    parser.add_argument(
        "--sequence",
        required=True,
        help="EuRoC/ASL folder (real or from `vio synth`), ROS 1 .bag, ROS 2 bag folder, .mcap, or a track replay CSV",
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
        "--motion-evidence",
        choices=("on", "off"),
        default=None,
        help="each track's geometry decides with its looks whether it moves (default: off, looks alone)",
    )
    parser.add_argument(
        "--estimate-time-offset",
        choices=("on", "off"),
        default=None,
        help="estimate the camera-IMU time offset while running, from the calibration's value (default: off)",
    )
    parser.add_argument(
        "--estimate-extrinsics",
        choices=("on", "off"),
        default=None,
        help="estimate the camera-IMU rotation while running, from the calibration's (mono; default: off)",
    )
    parser.add_argument(
        "--descriptor",
        choices=DESCRIPTORS,
        default=None,
        help="descriptor verifying tracks (default: mdnet)",
    )
    parser.add_argument(
        "--classifier",
        choices=CLASSIFIERS,
        default=None,
        help="corner classifier (default: mdnet; oracle: synthetic label images, motion-oracle: their motion truth)",
    )
    parser.add_argument("--weights", default=None, help="MD-Net weights file (default: the packaged one)")
    parser.add_argument("--max-frames", type=int, default=None, help="stop after this many camera frames")
    parser.add_argument(
        "--stereo", action="store_true", help="also use the right camera (EuRoC cam1): stereo matches give depth"
    )
    parser.add_argument(
        "--calib", default=None, help="Kalibr camchain-imucam.yaml (needed for a bag; replaces a folder's cameras)"
    )
    parser.add_argument("--imu-calib", default=None, help="Kalibr imu.yaml (noise model; replaces a folder's imu0)")
    parser.add_argument("--image-topic", default=None, help="bag: the (left) camera's topic (default: found)")
    parser.add_argument("--image-topic-right", default=None, help="bag, --stereo: the right camera's topic")
    parser.add_argument("--imu-topic", default=None, help="bag: the IMU topic (default: found)")
    parser.add_argument(
        "--gt-topic", default=None, help="bag: ground-truth pose topic for the scoring (default: the only one)"
    )
    parser.add_argument("--plot", action="store_true", help="write DIR/trajectory.png (with ground truth if any)")
    parser.add_argument(
        "--view",
        nargs="?",
        const="spawn",
        default=None,
        metavar="ADDRESS",
        help="stream the run to the Rerun viewer: spawned, or the one at ADDRESS (needs mdvio[viz])",
    )
    parser.add_argument("--rrd", default=None, help="record the same stream to this Rerun file (needs mdvio[viz])")
    parser.add_argument(
        "--mcap", default=None, help="write the run as an MCAP file with Foxglove's schemas (needs mdvio[viz])"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _config(args: argparse.Namespace):
    from mdvio.vio.config import load_config

    config = load_config(args.config)
    if args.motion_filter is not None:
        config.frontend.filter.motion_filter = args.motion_filter == "on"
    if args.motion_evidence is not None:
        config.frontend.filter.motion_evidence = args.motion_evidence == "on"
    if args.estimate_time_offset is not None:
        config.backend.calibration.time_offset = args.estimate_time_offset == "on"
    if args.estimate_extrinsics is not None:
        config.backend.calibration.extrinsic_rotation = args.estimate_extrinsics == "on"
    if args.descriptor is not None:
        config.frontend.verification.descriptor = args.descriptor
    for key in ("classifier", "weights", "max_frames"):
        if getattr(args, key) is not None:
            try:
                setattr(config.run if key == "max_frames" else config.frontend.classification, key, getattr(args, key))
            except InvalidValueError as err:  # the config's own check, worded for the flag
                raise InvalidValueError(f"--{key.replace('_', '-')}: {str(err).partition(': ')[2]}") from None
    config.run.stereo = config.run.stereo or args.stereo
    config.run.progress = not args.quiet
    return config


def _bag_topics(args: argparse.Namespace, stereo: bool):
    from mdvio.datasets.open_sequence import BagTopics

    return BagTopics(
        calib=Path(args.calib) if args.calib else None,
        imu_calib=Path(args.imu_calib) if args.imu_calib else None,
        image=args.image_topic,
        image_right=args.image_topic_right,
        imu=args.imu_topic,
        groundtruth=args.gt_topic,
        stereo=stereo,
    )


def _view(args: argparse.Namespace, sequence: Path):
    """The viewer outputs the flags ask for (None: none), checked before the run starts."""
    from mdvio.vio.viewer.run_view import open_view

    if (args.view or args.rrd or args.mcap) and not (sequence.is_dir() or _is_bag(sequence)):
        raise MdvioError("--view, --rrd and --mcap show a recording (a folder or a bag), not a track replay")
    rrd, mcap = (Path(p) if p else None for p in (args.rrd, args.mcap))
    return open_view(rrd, mcap, args.view, sequence.name, args.overwrite)


def _is_bag(path: Path) -> bool:
    from mdvio.datasets.rosbag.recording import is_bag

    return is_bag(path)


def _say_view(args: argparse.Namespace, view) -> None:
    """One line per viewer output: where it went, and what it lost."""
    for flag, path in (("rrd", args.rrd), ("mcap", args.mcap)):
        if path:
            print(f"{flag}: {path}")
    if view.dropped_frames:
        print(f"the live view fell behind and skipped {view.dropped_frames} frames (the estimator used them all)")
    if view.error:
        print(f"the viewer output stopped early: {view.error}")


def run(args: argparse.Namespace) -> int:
    """Dispatch on the input kind and run the matching pipeline."""
    sequence, out = Path(args.sequence), Path(args.out)
    if not sequence.exists():
        raise MdvioError(f"{sequence}: no such file or folder")
    config = _config(args)
    for flag in ("calib", "imu_calib"):
        if getattr(args, flag) and not Path(getattr(args, flag)).is_file():
            raise MdvioError(f"--{flag.replace('_', '-')} {getattr(args, flag)}: no such file")
    from mdvio.datasets.rosbag.recording import is_bag
    from mdvio.vio.pipeline.one_run import run_input
    from mdvio.vio.report.output_folder import check_output_folder, staged_output

    seq = None
    if sequence.is_dir() or is_bag(sequence):  # read (and its streams checked) once, before anything is written
        from mdvio.datasets.open_sequence import open_sequence

        check_output_folder(out, args.overwrite)  # a refused --out is said before a long read
        seq = open_sequence(sequence, _bag_topics(args, config.run.stereo))
    view = _view(args, sequence)
    try:
        with staged_output(out, args.overwrite) as staging:
            report = run_input(sequence, staging, config, args.plot, seq, view)
    finally:
        if view is not None:
            view.close()
            _say_view(args, view)
    backend = report.backend_report
    estimator = (
        f"init {backend.init_mode} at {backend.init_t_s} s, {backend.keyframes} keyframes, backend "
        f"{backend.backend_ms_median} ms median, {backend.resets} resets"
        if backend is not None
        else "the backend gave no report"
    )
    print(
        f"{report.poses_written} poses -> {out / 'trajectory.txt'} ({report.smoothed_poses_written} smoothed "
        f"keyframes -> trajectory_smoothed.txt); {estimator}"
        + (f", real-time factor {report.realtime_factor}" if report.realtime_factor is not None else "")
    )
    for smoothed, what in ((False, "ATE RMSE vs the sequence's ground truth"), (True, "  smoothed keyframes")):
        score = report.score(smoothed)
        if score is not None:
            print(f"{what}: {score.se3.ate_rmse_m:.4f} m (se3), {score.posyaw.ate_rmse_m:.4f} m (posyaw)")
    if args.plot:
        print(f"plot: {out / 'trajectory.png'}")
    return 0

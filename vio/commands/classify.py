"""`vio classify`: MD-Net's motion classes for every image of a folder or sequence, as class-id PNGs and overlays."""

from __future__ import annotations

import argparse
from pathlib import Path

from mdvio.errors import InputError

HELP = "Classify images with MD-Net: <name>.png class ids (0 unstable, 1 moving, 2 static) and <name>_overlay.png."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio classify`."""
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--images", help="folder of images (png, jpg, ...; colour is converted to gray)")
    source.add_argument(
        "--sequence", help="EuRoC/ASL folder: its cam0 frames, named by timestamp (with --belief also a ROS bag)"
    )
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--weights", default=None, help="MD-Net weights file (default: the packaged one)")
    parser.add_argument("--labels", default=None, help="folder of <name>.png label images: score IoU against them")
    parser.add_argument(
        "--class-map",
        choices=("camvid", "cityscapes", "motion"),
        default="motion",
        help="what the label images hold: CamVid or Cityscapes ids, or motion ids 0/1/2/255 (default)",
    )
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    parser.add_argument(
        "--belief",
        action="store_true",
        help="with --sequence: run it as `vio run` does (IMU, smoother, motion evidence) and draw which tracks the"
        " motion belief let in (<t_ns>_belief.png: green used, red held out; belief_summary.json; the run in run/)",
    )
    parser.add_argument("--config", default=None, help="with --belief: YAML overrides of the built-in configuration")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """List the images, classify them, print the one-line summary."""
    from tqdm import tqdm

    from mdvio.frontend.classifiers import MDNetClassifier
    from mdvio.frontend.weights import load_mdnet
    from mdvio.vio.tools.classify_images import classify_images, list_images

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    if args.labels is not None and not Path(args.labels).is_dir():
        raise InputError(f"--labels {args.labels}: folder not found")
    if args.threads < 1:
        raise InputError(f"--threads {args.threads}: must be >= 1")
    if args.belief:
        return _run_belief(args, out)
    if args.images:
        images = list_images(args.images)
    else:
        from mdvio.datasets.euroc.reader import open_euroc

        images = [(str(f.t_ns), Path(f.path)) for f in open_euroc(args.sequence).frames(0)]
    classifier = MDNetClassifier(load_mdnet(args.weights), args.threads)
    bar = None if args.no_progress else (lambda items: tqdm(items, desc="vio classify", unit="image", leave=False))
    class_map = None if args.class_map == "motion" else args.class_map
    try:
        totals = classify_images(images, out, classifier, labels_dir=args.labels, class_map=class_map, progress=bar)
    except OSError as err:
        raise InputError(f"--out {out}: cannot write ({err})") from err
    if len(totals.skipped) == len(images):
        raise InputError(f"{args.images or args.sequence}: none of the {len(images)} images decodes")
    print(f"vio classify: {totals.summary_line(len(images) - len(totals.skipped))} -> {out}")
    return 0


def _run_belief(args: argparse.Namespace, out: Path) -> int:
    """`--belief`: the sequence (a folder, or a bag with its Kalibr files beside it) through the pipeline, its
    tracks drawn as the belief judged them."""
    from mdvio.datasets.open_sequence import open_sequence
    from mdvio.vio.config import load_config
    from mdvio.vio.pipeline.frame_loop import run_sequence
    from mdvio.vio.tools.belief_overlays import BeliefOverlays

    if not args.sequence:
        raise InputError("--belief needs --sequence (a recording with its IMU)")
    config = load_config(args.config)
    config.frontend.filter.motion_evidence = True
    config.frontend.inference.torch_threads = args.threads
    config.run.progress = not args.no_progress
    if args.weights:
        config.frontend.classification.weights = args.weights
    seq = open_sequence(args.sequence)
    overlays = BeliefOverlays(out, seq.frames(0))
    try:
        run_sequence(args.sequence, out / "run", config, seq, observer=overlays)
    finally:
        summary = overlays.write_summary()
    print(
        f"vio classify --belief: {summary['tracks']} tracks, {summary['tracks_static_at_end']:.1%} believed static at "
        f"their last frame, {summary['observations_used']:.1%} of observations used -> {out}"
    )
    return 0

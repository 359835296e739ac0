"""`vio demo`: the main job on a built-in default — make a dynamic street sequence, run VIO on it, score it."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

HELP = "Main job on a built-in default: synthesise a dynamic street sequence, `vio run` it, `vio eval` it."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio demo`."""
    parser.add_argument("--out", default="demo_out", help="output folder (default: demo_out)")
    parser.add_argument("--seed", type=int, default=7, help="seed of the synthetic sequence (default: 7)")
    parser.add_argument("--duration", type=float, default=12.0, help="sequence length, s (default: 12)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def _use_packaged_or_oracle(config) -> None:
    """MD-Net when trained weights are packaged; otherwise the synthetic label oracle and ORB (said on stdout)."""
    from mdvio.errors import MdvioError
    from mdvio.frontend.weights import default_weights_path

    try:
        default_weights_path(config.frontend.classification.preset)
    except MdvioError:
        print("note: no packaged MD-Net weights yet; the synthetic label oracle classifies corners, ORB verifies")
        config.frontend.classification.classifier, config.frontend.verification.descriptor = "oracle", "orb"


def run(args: argparse.Namespace) -> int:
    """Synthesise, run, evaluate; print the ATE and where the files are."""
    from mdvio.datasets.euroc.reader import open_euroc
    from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence
    from mdvio.eval.evaluate import compare
    from mdvio.eval.plots import write_plots
    from mdvio.eval.report import format_table
    from mdvio.eval.trajectory import Trajectory
    from mdvio.eval.trajectory_io import read_trajectory
    from mdvio.vio.config import PipelineConfig
    from mdvio.vio.pipeline.frame_loop import run_sequence

    out = Path(args.out)
    # Recordings usually start standing still; the static start initialises gravity and gyro bias cleanly.
    synth = SynthConfig("dynamic", seed=args.seed, duration_s=args.duration, static_start_s=1.0, cityscapes_every=0)
    sequence = generate_sequence(synth, out / "sequence", progress=not args.no_progress)
    config = PipelineConfig()
    _use_packaged_or_oracle(config)
    config.run.progress = not args.no_progress
    report = run_sequence(sequence, out / "run", config)
    truth = open_euroc(sequence).groundtruth
    assert truth is not None  # generate_sequence writes the ground truth
    gt = Trajectory.from_T(truth.t_ns * 1e-9, truth.T_W_B)
    cmp = compare(gt, read_trajectory(out / "run" / "trajectory.txt", "tum"), "posyaw", max_dt=0.005)
    (out / "eval").mkdir(parents=True, exist_ok=True)
    (out / "eval" / "eval.json").write_text(json.dumps(cmp.summary, indent=2) + "\n")
    plots = write_plots(cmp, out / "eval")
    print(format_table(cmp.summary))
    print(f"\nsequence: {sequence} ({report.frames} frames, dynamic street, seed {args.seed})")
    backend = report.backend_report
    print(
        f"vio run:  {report.poses_written} poses, real-time factor {report.realtime_factor}, "
        f"classifier {config.frontend.classification.classifier}, init {backend.init_mode if backend else 'none'}"
    )
    print(f"ATE RMSE (posyaw): {cmp.summary['ate']['rmse']:.3f} m over {cmp.summary['path_length_m']:.1f} m")
    smoothed = compare(gt, read_trajectory(out / "run" / "trajectory_smoothed.txt", "tum"), "posyaw", max_dt=0.005)
    print(f"  smoothed keyframes (trajectory_smoothed.txt): {smoothed.summary['ate']['rmse']:.3f} m")
    print(f"plots:    {', '.join(str(p) for p in plots)}")
    return 0

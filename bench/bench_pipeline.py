"""Speed and accuracy of `vio run` end to end: a synthetic 752x480 20 Hz street sequence and the real excerpt.

Prints the real-time factor (sequence duration / wall time), the per-stage budget (mean ms per frame and
median / p95 where the stage ran), the CPU time of each process (the pipeline's: frontend, MD-Net, decoding; the
backend's own) and the ATE. Not part of the test suite: a 60 s sequence takes minutes.

    python bench/bench_pipeline.py [--duration 60] [--preset dynamic] [--classifier mdnet|oracle|none]
        [--descriptor mdnet|orb|freak] [--static-start 1] [--out DIR] [--sequence DIR] [--config FILE] [--no-real]

`--sequence` runs on a street made before (e.g. bench/bench_pipeline_seeds.py's cache) instead of generating one,
so that runs to compare (this tree against another, alternating) see the same frames.
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
from pathlib import Path

import torch

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence
from mdvio.json_record import to_json
from mdvio.shared_data import shared_data
from mdvio.vio.config import load_config
from mdvio.vio.pipeline.frame_loop import run_sequence
from mdvio.vio.report.scoring import score_run

REAL_EXCERPT = Path(shared_data("euroc_v101_micro"))


def _run(sequence: Path, out: Path, classifier: str, descriptor: str, config_path: str | None) -> dict:
    config = load_config(config_path)
    config.frontend.classification.classifier, config.frontend.verification.descriptor = classifier, descriptor
    config.run.progress = True
    report = to_json(run_sequence(sequence, out, config))
    report["score"] = to_json(score_run(out / "trajectory.txt", open_euroc(sequence).groundtruth))
    return report


def _print(name: str, report: dict) -> None:
    frames = max(report["frames_processed"], 1)
    print(
        f"\n== {name}: {report['frames']} frames, {report['sequence_duration_s']} s, wall {report['wall_s']} s, "
        f"real-time factor {report['realtime_factor']}"
    )
    print(f"{'stage':<18}{'ms/frame':>10}{'median':>10}{'p95':>10}{'runs':>8}")
    for stage, t in sorted(report["stages_ms"].items(), key=lambda kv: -kv[1]["total_s"]):
        per_frame = 1e3 * t["total_s"] / frames
        print(f"{stage:<18}{per_frame:>10.2f}{t['median_ms']:>10.2f}{t['p95_ms']:>10.2f}{t['count']:>8}")
    cpu = report.get("cpu_s") or {}
    backend = report["backend"]
    keyframes = max(backend["keyframes"], 1)
    pipeline_s, backend_s = cpu.get("pipeline", float("nan")), cpu.get("backend", float("nan"))
    print(
        f"CPU: pipeline process {pipeline_s:.1f} s ({1e3 * pipeline_s / frames:.1f} ms/frame), backend process "
        f"{backend_s:.1f} s ({1e3 * backend_s / keyframes:.1f} ms/keyframe); backend {backend['backend_ms_median']} "
        f"ms median, {backend['backend_ms_p95']} ms p95 a keyframe"
    )
    print(
        f"init {backend['init_mode']} at {backend['init_t_s']} s, {backend['keyframes']} keyframes, "
        f"{backend['resets']} resets; RANSAC inliers {report['frontend'].get('ransac_inlier_ratio_mean')}"
    )
    print(f"score: {json.dumps(report['score'])}")


def main() -> None:
    """Run the benchmark and print its numbers and the machine they came from."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--preset", default="dynamic")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--static-start", type=float, default=1.0, help="seconds standing still at the start")
    parser.add_argument("--classifier", default="mdnet", choices=("mdnet", "oracle", "none"))
    parser.add_argument("--descriptor", default="mdnet", choices=("mdnet", "orb", "freak", "none"))
    parser.add_argument("--out", default=None, help="keep outputs here (default: a temporary folder)")
    parser.add_argument("--sequence", default=None, help="run on this EuRoC folder instead of generating a street")
    parser.add_argument("--config", default=None, help="YAML overrides, as `vio run --config`")
    parser.add_argument("--no-real", action="store_true", help="skip the real excerpt")
    args = parser.parse_args()
    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="mdvio_bench_"))
    print(
        f"machine: {platform.processor() or platform.machine()}, {torch.get_num_threads()} torch threads, "
        f"python {platform.python_version()}, torch {torch.__version__}"
    )
    if args.sequence:
        sequence, name = Path(args.sequence), args.sequence
    else:
        synth = SynthConfig(
            args.preset, seed=args.seed, duration_s=args.duration, static_start_s=args.static_start, cityscapes_every=0
        )
        sequence, name = generate_sequence(synth, root / "synthetic", progress=True), f"synthetic {args.preset}"
        name += f" seed {args.seed}"
    _print(name, _run(sequence, root / "run_synthetic", args.classifier, args.descriptor, args.config))
    if REAL_EXCERPT.exists() and not args.no_real:
        classifier = "none" if args.classifier == "oracle" else args.classifier
        descriptor = "orb" if classifier == "none" and args.descriptor == "mdnet" else args.descriptor
        run = _run(REAL_EXCERPT, root / "run_real", classifier, descriptor, args.config)
        _print("real EuRoC V1_01 excerpt", run)
    print(f"\noutputs under {root}")


if __name__ == "__main__":
    main()

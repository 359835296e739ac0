"""`vio run` accuracy over several synthetic streets: one street is not a score (the 60 s dynamic seed 1 ATE moves
between 0.09 and 0.72 m with which tracks verification drops).

Generates the dynamic street of each seed once (kept under `--cache`, reused by later runs), runs the pipeline on
each with the given weights, and prints one JSON line per seed and a summary line (mean and median se3 ATE).

Run: `python bench/bench_pipeline_seeds.py [--seeds 1 2 3 4 5] [--duration 60] [--weights FILE] [--cache DIR]
[--motion-filter on|off] [--descriptor mdnet|orb|freak|none] [--config FILE]`
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence
from mdvio.json_record import to_json
from mdvio.vio.config import PipelineConfig, load_config
from mdvio.vio.pipeline.frame_loop import run_sequence
from mdvio.vio.report.scoring import score_run


def street(cache: Path, seed: int, duration_s: float) -> Path:
    """The EuRoC-layout folder of the dynamic street `seed` (generated on first use, as `bench_pipeline.py`)."""
    folder = cache / f"dynamic_s{seed}_{duration_s:g}s" / "synthetic"
    if not (folder / "mav0").is_dir():
        synth = SynthConfig("dynamic", seed=seed, duration_s=duration_s, static_start_s=1.0, cityscapes_every=0)
        generate_sequence(synth, folder, progress=False)
    return folder


def bench_config(args: argparse.Namespace) -> PipelineConfig:
    """The `--config` file (or the built-in configuration) with the bench's command-line settings on top."""
    config = load_config(args.config)
    config.run.progress = False
    if args.weights is not None:  # else the config file's, or the packaged default
        config.frontend.classification.weights = args.weights
    config.frontend.verification.descriptor = args.descriptor
    config.frontend.filter.motion_filter = args.motion_filter == "on"
    return config


def run_one(sequence: Path, out: Path, config: PipelineConfig) -> dict:
    """One `vio run` with the bench's configuration; its se3/posyaw scores and the frontend's counts."""
    report = to_json(run_sequence(sequence, out, config))
    truth = open_euroc(sequence).groundtruth
    score = to_json(score_run(out / "trajectory.txt", truth))
    smoothed = to_json(score_run(out / "trajectory_smoothed.txt", truth))
    return {
        "ate_se3_m": round(score["se3"]["ate_rmse_m"], 4),
        "ate_posyaw_m": round(score["posyaw"]["ate_rmse_m"], 4),
        "smoothed_ate_se3_m": round(smoothed["se3"]["ate_rmse_m"], 4),
        "desc_rejected": report["frontend"].get("desc_rejected"),
        "resets": report["backend"]["resets"],
        "status": report["status"],
        "realtime_factor": report["realtime_factor"],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--weights", default=None, help="MD-Net weights (default: the packaged ones)")
    parser.add_argument("--descriptor", default="mdnet", choices=("mdnet", "orb", "freak", "none"))
    parser.add_argument("--motion-filter", default="on", choices=("on", "off"))
    parser.add_argument("--config", default=None, help="YAML overrides, as `vio run --config`")
    parser.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "mdvio_streets"), help="sequences here")
    args = parser.parse_args()
    cache = Path(args.cache)
    config = bench_config(args)
    ate, smoothed = [], []
    with tempfile.TemporaryDirectory(prefix="mdvio_seeds_") as runs:
        for seed in args.seeds:
            row = run_one(street(cache, seed, args.duration), Path(runs) / f"s{seed}", config)
            ate.append(row["ate_se3_m"])
            smoothed.append(row["smoothed_ate_se3_m"])
            print(json.dumps({"seed": seed} | row), flush=True)
    summary = {"mean_ate_se3_m": round(float(np.mean(ate)), 4), "median_ate_se3_m": round(float(np.median(ate)), 4)}
    summary["smoothed_mean_ate_se3_m"] = round(float(np.mean(smoothed)), 4)
    weights = config.frontend.classification.weights or "default"
    print(json.dumps(summary | {"weights": weights, "config": args.config, "seeds": args.seeds}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The motion belief's acceptance runs: synthetic streets x motion judgements, ATE and the motion truth of what
the estimator used.

For each `--preset` and seed the street is generated once (kept under `--cache`), then `vio run` runs once per
judgement (`vio ablate`'s variants: `off` no judgement, `looks` MD-Net alone, `geometry` no classifier,
`both` MD-Net + geometry, `oracle` the street's motion truth as the classifier). One JSON line per run (se3 ATE,
tracks a frame and of them used by the estimator, share of used observations that move, share of
static-but-movable corners used, real-time factor), then one summary line per judgement (mean ATE over the seeds).

Run: `python bench/bench_motion_belief.py --preset dynamic --seeds 1 2 3 4 5 --judges looks both off`
     `python bench/bench_motion_belief.py --preset hard --seeds 1 2 3 --judges looks both oracle`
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
from mdvio.vio.config import load_config
from mdvio.vio.pipeline.frame_loop import run_sequence
from mdvio.vio.report.scoring import score_run
from mdvio.vio.studies.variants import JUDGES, parse_variant, variant_config


def street(cache: Path, preset: str, seed: int, duration_s: float) -> Path:
    """The EuRoC-layout folder of street `preset` / `seed` (generated on first use; the same settings as
    `bench/bench_pipeline_seeds.py`, so a dynamic street equals its)."""
    folder = cache / f"{preset}_s{seed}_{duration_s:g}s" / "synthetic"
    if not (folder / "mav0").is_dir():
        synth = SynthConfig(preset, seed=seed, duration_s=duration_s, static_start_s=1.0, cityscapes_every=0)
        generate_sequence(synth, folder, progress=False)
    return folder


def run_one(sequence: Path, out: Path, judge: str, config_file: str | None) -> dict:
    """One `vio run` of `sequence` with the judgement `judge`; its score and the motion truth of what it used."""
    config = variant_config(load_config(config_file), parse_variant(f"mdnet-{judge}"))
    config.run.progress = False
    report = to_json(run_sequence(sequence, out, config))
    score = to_json(score_run(out / "trajectory.txt", open_euroc(sequence).groundtruth))
    frontend = report["frontend"]
    truth = frontend.get("kept_true_class", {})
    return {
        "ate_se3_m": round(score["se3"]["ate_rmse_m"], 4),
        "tracks_per_frame": round(frontend["tracks_per_frame_mean"], 1),
        "tracks_used_per_frame": frontend["tracks_used_per_frame_mean"],
        "used_moving_now": truth.get("used_moving_now"),
        "static_movable_used": truth.get("static_movable_used"),
        "motion_belief": report["backend"].get("motion_belief"),
        "resets": report["backend"]["resets"],
        "realtime_factor": report["realtime_factor"],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="dynamic", help="vio synth preset (dynamic, hard, ...)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--judges", nargs="+", default=["looks", "both"], choices=tuple(JUDGES))
    parser.add_argument("--config", default=None, help="YAML overrides, as `vio run --config`")
    parser.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "mdvio_streets"), help="sequences here")
    args = parser.parse_args()
    ate: dict[str, list[float]] = {j: [] for j in args.judges}
    with tempfile.TemporaryDirectory(prefix="mdvio_belief_") as runs:
        for seed in args.seeds:
            sequence = street(Path(args.cache), args.preset, seed, args.duration)
            for judge in args.judges:
                row = run_one(sequence, Path(runs) / f"s{seed}_{judge}", judge, args.config)
                ate[judge].append(row["ate_se3_m"])
                print(json.dumps({"preset": args.preset, "seed": seed, "judge": judge} | row), flush=True)
    for judge, values in ate.items():
        print(json.dumps({"judge": judge, "mean_ate_se3_m": round(float(np.mean(values)), 4), "seeds": args.seeds}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

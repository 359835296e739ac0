"""Backend accuracy over several simulated sequences: one seed is not a score (60 s mono ATE spans 0.03-0.10 m).

Runs `vio.studies.backend_scenario.run_synthetic` (1 px, our frontend's 140 tracks per frame: `FRONTEND_TRACKS`;
every frame a keyframe: `FULL_RATE_CONFIG`, or `BackendConfig`'s 10 Hz with `--keyframes 10hz`: `SYNTHETIC_CONFIG`)
for static and moving starts over seeds, optionally with backend settings or the simulated tracks changed, and
prints one JSON line per run and a summary line: the causal poses' ATE (`trajectory.txt`; also after a sim3
alignment, which forgives the scale error) and the smoothed keyframes' (`trajectory_smoothed.txt`). `--set
window.lag_s=70` is a full batch (nothing marginalised): what the data allow at that keyframe rate.

Run: `python bench/bench_backend_seeds.py [--seeds 1 2 3 4 5] [--starts static moving] [--duration 60]
[--outliers 0.05] [--lifetime 30] [--tracks 140] [--keyframes every-frame|10hz] [--set window.lag_s=4.0 ...]`
(`--set SECTION.FIELD=VALUE`: a `BackendConfig` section and one of its fields, as in `vio config --show`)
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

import numpy as np
import yaml

from mdvio.backend.config import BackendConfig
from mdvio.errors import MdvioError
from mdvio.json_record import to_json
from mdvio.vio.config import PipelineConfig, apply_overrides
from mdvio.vio.studies.backend_scenario import FRONTEND_TRACKS, KEYFRAME_RATES, run_synthetic

STARTS = {"static": 1.5, "moving": 0.0}  # seconds standing still before the motion


def with_overrides(base: BackendConfig, items: list[str]) -> BackendConfig:
    """`base` with `["window.lag_s=4.0", "vision.keep_leaving_tracks=false"]` applied, checked and typed as a
    `--config` file's `backend:` section is (unknown names, and old flat ones, are one-line errors)."""
    overrides: dict = {}
    for item in items:
        name, _, value = item.partition("=")
        section, _, key = name.rpartition(".")
        if not value:
            raise SystemExit(f"--set {item!r}: expected SECTION.FIELD=VALUE")
        # a flat name goes in as it is: the config loader says which section it moved to
        target = overrides.setdefault(section, {}) if section else overrides
        target[key] = yaml.safe_load(value)
    try:
        return apply_overrides(PipelineConfig(backend=base), {"backend": overrides}, "--set").backend
    except MdvioError as err:
        raise SystemExit(str(err)) from None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--outliers", type=float, default=0.0, help="share of observations made outliers")
    parser.add_argument("--set", nargs="*", default=[], metavar="SECTION.FIELD=VALUE", help="BackendConfig overrides")
    parser.add_argument("--starts", nargs="+", choices=list(STARTS), default=list(STARTS), help="starts to run")
    parser.add_argument(
        "--lifetime",
        type=float,
        default=FRONTEND_TRACKS.mean_lifetime_frames,
        help="simulated tracks' mean lifetime, frames",
    )
    parser.add_argument("--tracks", type=int, default=FRONTEND_TRACKS.max_tracks, help="tracks kept per frame")
    parser.add_argument("--keyframes", choices=list(KEYFRAME_RATES), default="every-frame", help="keyframe rate")
    args = parser.parse_args()
    config = with_overrides(KEYFRAME_RATES[args.keyframes], args.set)
    tracks = replace(
        FRONTEND_TRACKS, outlier_fraction=args.outliers, mean_lifetime_frames=args.lifetime, max_tracks=args.tracks
    )
    ate = {start: [] for start in args.starts}
    smoothed = {start: [] for start in args.starts}
    for start in args.starts:
        still_s = STARTS[start]
        for seed in args.seeds:
            run = run_synthetic(args.duration, still_s, tracks, config=config, seed=seed)
            rep = to_json(run.est.report())
            ate[start].append(run.result["ate"]["rmse"])
            smoothed[start].append(run.smoothed_result["ate"]["rmse"])
            row = {"start": start, "seed": seed, "ate_se3_m": round(ate[start][-1], 4)}
            row |= {"smoothed_ate_se3_m": round(smoothed[start][-1], 4), "sim3_scale": round(run.sim3_scale, 5)}
            row |= {"ate_sim3_m": round(run.sim3_ate_m, 4)}
            print(json.dumps(row | {k: rep[k] for k in ("resets", "backend_ms_median", "init_t_s")}), flush=True)
    summary = {"mean_ate_se3_m": _means(ate), "smoothed": _means(smoothed), "outliers": args.outliers}
    summary |= {"lifetime_frames": args.lifetime, "tracks": args.tracks, "keyframes": args.keyframes}
    print(json.dumps(summary | {"overrides": args.set}))
    return 0


def _means(ate: dict[str, list[float]]) -> dict[str, float]:
    every = [a for values in ate.values() for a in values]
    return {k: round(float(np.mean(v)), 4) for k, v in ate.items()} | {"all": round(float(np.mean(every)), 4)}


if __name__ == "__main__":
    sys.exit(main())

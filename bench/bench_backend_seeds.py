"""Backend accuracy over several simulated sequences: one seed is not a score (60 s mono ATE spans 0.03-0.10 m).

Runs `backend.scenario.run_synthetic` (1 px, our frontend's 140 tracks per frame: `FRONTEND_TRACKS`; every frame a
keyframe: `FULL_RATE_CONFIG`, or `BackendConfig`'s 10 Hz with `--keyframes 10hz`: `SYNTHETIC_CONFIG`) for static and
moving starts over seeds, optionally with backend settings or the simulated tracks changed, and prints one JSON line
per run and a summary line: the causal poses' ATE (`trajectory.txt`; also after a sim3 alignment, which forgives the
scale error) and the smoothed keyframes' (`trajectory_smoothed.txt`). `--set window.lag_s=70` is a full batch (nothing
marginalised): what the data allow at that keyframe rate.

Run: `python bench/bench_backend_seeds.py [--seeds 1 2 3 4 5] [--starts static moving] [--duration 60]
[--outliers 0.05] [--lifetime 30] [--tracks 140] [--keyframes every-frame|10hz] [--set window.lag_s=4.0 ...]`
(`--set SECTION.FIELD=VALUE`: a `BackendConfig` section and one of its fields, as in `vio config --show`)
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import fields, replace

import numpy as np

from mdvio.backend.config import BackendConfig, replaced, section_of
from mdvio.backend.scenario import FRONTEND_TRACKS, KEYFRAME_RATES, run_synthetic

_SECTIONS = {f.name for f in fields(BackendConfig)}
STARTS = {"static": 1.5, "moving": 0.0}  # seconds standing still before the motion


def parse_overrides(items: list[str]) -> dict[str, dict[str, object]]:
    """`["window.lag_s=4.0", "vision.keep_leaving_tracks=false"]` -> typed overrides per `BackendConfig` section
    (`replaced`'s arguments); unknown names are errors, an old flat name says its section."""
    default = BackendConfig()
    out: dict[str, dict[str, object]] = {}
    for item in items:
        name, _, value = item.partition("=")
        section, _, key = name.rpartition(".")
        known = {f.name: f.type for f in fields(getattr(default, section))} if section in _SECTIONS else {}
        if key not in known or not value:
            moved = section_of(name)
            hint = f" ({name} is in section {moved}: {moved}.{name})" if moved else ""
            raise SystemExit(f"--set {item!r}: expected SECTION.FIELD=VALUE, a BackendConfig section's field{hint}")
        kind = str(known[key])  # annotations are strings here (postponed evaluation)
        if kind == "bool":
            typed: object = value.lower() in ("1", "true", "yes")
        else:
            typed = int(value) if kind == "int" else float(value)
        out.setdefault(section, {})[key] = typed
    return out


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
    config = replaced(KEYFRAME_RATES[args.keyframes], **parse_overrides(args.set))
    tracks = replace(
        FRONTEND_TRACKS, outlier_fraction=args.outliers, mean_lifetime_frames=args.lifetime, max_tracks=args.tracks
    )
    ate = {start: [] for start in args.starts}
    smoothed = {start: [] for start in args.starts}
    for start in args.starts:
        still_s = STARTS[start]
        for seed in args.seeds:
            run = run_synthetic(args.duration, still_s, tracks, config=config, seed=seed)
            rep = run.est.report()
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

"""Backend benchmark: the eqvio file against V1_01 ground truth, and 60 s synthetic runs (issue 4 acceptance).

Run: `python bench/bench_backend.py [--quick] [--tracks 140] [--keyframes every-frame|10hz]` (prints one JSON line
per case: the causal poses' ATE and the smoothed keyframes'). The eqvio file runs with `BackendConfig`'s defaults, the
synthetic cases with every frame a keyframe (`vio.studies.backend_scenario.FULL_RATE_CONFIG`) unless `--keyframes 10hz`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

from mdvio.backend.config import BackendConfig
from mdvio.backend.estimator import NOMINAL_FOCAL_PX, VioEstimator
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE
from mdvio.datasets.track_file import bundled_eqvio_path, read_track_file
from mdvio.eval.evaluate import evaluate
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.json_record import to_json
from mdvio.shared_data import shared_data
from mdvio.vio.studies.backend_scenario import (
    FRONTEND_TRACKS,
    KEYFRAME_RATES,
    run_frames,
    run_synthetic,
    states_trajectory,
)

GT_V101 = Path(shared_data("acceptance", "euroc_v101_gt.txt"))


def bench_eqvio() -> dict:
    """ATE (se3, sim3 scale) and per-keyframe time on GTSAM's eqvio file."""
    tracks = read_track_file(bundled_eqvio_path())
    est = VioEstimator(tracks.T_B_C, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE)
    est.add_imu(tracks.imu)
    tic = time.perf_counter()
    states, smoothed = run_frames(est, tracks.frames)
    wall = time.perf_counter() - tic
    traj = states_trajectory(states)
    gt = read_trajectory(GT_V101)
    rep = to_json(est.report())
    return {
        "case": "eqvio_30s",
        "ate_se3_m": evaluate(gt, traj, align="se3")["ate"]["rmse"],
        "smoothed_ate_se3_m": evaluate(gt, states_trajectory(smoothed), align="se3")["ate"]["rmse"],
        "sim3_scale": evaluate(gt, traj, align="sim3")["scale"],
        "wall_s": wall,
        **{k: rep[k] for k in ("keyframes", "backend_ms_median", "backend_ms_p95", "resets", "init_mode")},
    }


def bench_synthetic(duration_s: float, n_tracks: int, config: BackendConfig) -> list[dict]:
    """Static/moving starts with and without 5 % outliers, a 3 s blackout, and both starts with stereo tracks;
    `n_tracks` simulated tracks per frame (the default: our frontend's,
    `vio.studies.backend_scenario.FRONTEND_TRACKS`)."""
    base = replace(FRONTEND_TRACKS, max_tracks=n_tracks)
    outliers = replace(base, outlier_fraction=0.05)
    cases = {
        "static_clean": dict(static_start_s=1.5, tracks=base),
        "static_outliers5": dict(static_start_s=1.5, tracks=outliers),
        "moving_clean": dict(tracks=base),
        "moving_outliers5": dict(tracks=outliers),
        "blackout_3s": dict(static_start_s=1.5, tracks=replace(base, blackouts_s=((10.0, 13.0),))),
        "static_clean_stereo": dict(static_start_s=1.5, tracks=base, stereo=True),
        "moving_outliers5_stereo": dict(tracks=outliers, stereo=True),
    }
    rows = []
    for name, kw in cases.items():
        run = run_synthetic(duration_s, config=config, **kw)
        res, rep = run.result, to_json(run.est.report())
        rows.append(
            {
                "case": f"{name}_{duration_s:.0f}s",
                "ate_se3_m": res["ate"]["rmse"],
                "smoothed_ate_se3_m": run.smoothed_result["ate"]["rmse"],
                "path_m": res["path_length_m"],
                "sim3_scale": run.sim3_scale,
                **{k: rep[k] for k in ("backend_ms_median", "backend_ms_p95", "resets", "init_mode", "init_t_s")},
            }
        )
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="20 s synthetic runs instead of 60 s")
    parser.add_argument("--tracks", type=int, default=FRONTEND_TRACKS.max_tracks, help="simulated tracks per frame")
    parser.add_argument("--keyframes", choices=list(KEYFRAME_RATES), default="every-frame", help="synthetic keyframes")
    args = parser.parse_args()
    synthetic = bench_synthetic(20.0 if args.quick else 60.0, args.tracks, KEYFRAME_RATES[args.keyframes])
    for row in [bench_eqvio(), *synthetic]:
        print(json.dumps({k: round(v, 4) if isinstance(v, float) else v for k, v in row.items()}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

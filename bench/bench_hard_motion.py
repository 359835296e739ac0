"""Hard motion on the dynamic street (mono, MD-Net, `vio run` defaults): a camera that only rotates, the same with
whip pans and motion blur, a car stopping at lights and a hovering MAV (traffic in view), a 2 s blackout.

Per run: exit code, status, resets and GTSAM exceptions (`backend.failures`), seconds without parallax, frames
without vision; the rotation RMSE after the best constant rotation and the rotation drift over the run, beside
the gyro's integrated alone (from the true first pose, its bias the mean over the static start: what a gyro
alone gives); ATE se3 where the camera translates; in each stop, how far the estimate moves while the body stands
still (10 s), causal and smoothed (the causal pose also moves as the window corrects the motion before the stop,
until that has left the window); after the blackout, the ATE RMSE from its end on, beside the same sequence without it.

Usage:
  python bench/bench_hard_motion.py --cases rotation pan stops hover blackout --seeds 1 2 --duration 60
      --work /tmp/hard [--reuse] [--json out.json]
  python bench/bench_hard_motion.py --score SEQUENCE RUN    (a rotation-only run made elsewhere: real footage)
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.synthetic.motion import STATIC_START_RAMP_S
from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence
from mdvio.eval.associate import associate
from mdvio.eval.evaluate import compare
from mdvio.eval.rotation_metrics import integrate_gyro, rotation_drift_deg, rotation_rmse_deg
from mdvio.eval.trajectory import Trajectory
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.report.run_report import read_report

STATIC_START_S = 1.5
CONFIG: Path | None = None  # `--config`: YAML overrides for every `vio run`
LAG_S = 2.5  # the window (backend.window.lag_s): the stop's first keyframes share it with the motion before
BLACKOUT = (30.0, 2.0, "dark")
CASES = {
    "rotation": {"motion": "rotation"},
    "pan": {"motion": "pan", "exposure_s": 0.006},
    "stops": {"motion": "car", "stops": ((15.0, 10.0), (40.0, 10.0))},
    "hover": {"motion": "mav", "stops": ((20.0, 10.0),)},
    "blackout": {"motion": "handheld", "blackouts": (BLACKOUT,)},
    "blackout-control": {"motion": "handheld"},  # the same sequence without the blackout
}
TRANSLATING = {"stops", "hover", "blackout", "blackout-control"}


def sequence(work: Path, case: str, seed: int, duration_s: float) -> Path:
    """The case's sequence under `work` (generated once)."""
    out = work / f"{case}_s{seed}"
    if not (out / "groundtruth.txt").is_file():
        config = SynthConfig(
            "dynamic", seed=seed, duration_s=duration_s, static_start_s=STATIC_START_S, cityscapes_every=0,
            **CASES[case],
        )  # fmt: skip
        generate_sequence(config, out, progress=False)
    return out


def _gyro_baseline(seq: Path, t_s: np.ndarray) -> np.ndarray:
    """The orientations at `t_s` of the gyro integrated alone from the true first pose, its bias the mean gyro
    over the static start."""
    data = open_euroc(seq, cam1=False)
    imu, gt = data.imu, data.groundtruth
    assert gt is not None, "synthetic sequences have ground truth"
    t_imu = imu.t_ns * 1e-9
    still = t_imu < t_imu[0] + STATIC_START_S - 0.2
    assert gt.t_ns[0] == imu.t_ns[0], "synthetic ground truth is sampled at the IMU's stamps"
    return integrate_gyro(t_imu, imu.gyro, imu.gyro[still].mean(0), gt.T_W_B[0, :3, :3], t_s)


def _still_drift_m(est: Trajectory, stops: tuple, t0_s: float, skip_s: float = 0.0) -> float | None:
    """The largest distance the estimate moves from where a stop's standstill begins (`skip_s` later), over its
    standstill."""
    worst = None
    for start, still in stops:
        a, b = t0_s + start + STATIC_START_RAMP_S + skip_s, t0_s + start + STATIC_START_RAMP_S + still
        inside = (est.t_s >= a) & (est.t_s <= b)
        if inside.sum() < 2:
            continue
        p = est.p[inside]
        drift = float(np.linalg.norm(p - p[0], axis=1).max())
        worst = drift if worst is None else max(worst, drift)
    return worst


def _ate_after(cmp_est: Trajectory, cmp_gt: Trajectory, t_from_s: float) -> float:
    after = cmp_gt.t_s >= t_from_s
    return float(np.sqrt(np.mean(np.sum((cmp_est.p[after] - cmp_gt.p[after]) ** 2, axis=1))))


def run_case(work: Path, case: str, seed: int, duration_s: float, reuse: bool) -> dict:
    """Run `vio run` on one sequence and score it."""
    seq = sequence(work, case, seed, duration_s)
    out = work / f"{case}_s{seed}_run"
    if not (reuse and (out / "report.json").is_file()):
        config = ["--config", str(CONFIG)] if CONFIG else []
        cmd = ["vio", "run", "--sequence", str(seq), "--out", str(out), "--overwrite", "--quiet", *config]
        subprocess.run(cmd, check=False)
    return {"case": case, "seed": seed} | score(seq, out, case)


def score(seq: Path, out: Path, case: str = "rotation") -> dict:
    """The scores of the run in `out` on the sequence `seq` (one with a static start of `STATIC_START_S`)."""
    report = read_report((out / "report.json").read_text())
    backend = report.backend
    row: dict = {"status": report.status}
    if backend is not None:
        row |= {
            "resets": backend.resets,
            "solver_exceptions": sum(f.kind == "solver" for f in backend.failures),
            "failures": sorted({f"{f.kind}->{f.action}" for f in backend.failures}),
            "no_parallax_s": getattr(backend, "no_parallax_s", None),
            "frames_without_vision": getattr(backend, "frames_without_vision", None),
        }
    est = read_trajectory(out / "trajectory.txt", "tum")
    data = open_euroc(seq, cam1=False)
    gt = Trajectory.from_T(data.groundtruth.t_ns * 1e-9, data.groundtruth.T_W_B)
    gi, ei = associate(gt.t_s, est.t_s, 0.005)
    R_gt, R_est = gt.R[gi], est.R[ei]
    R_gyro = _gyro_baseline(seq, gt.t_s[gi])
    row |= {
        "rot_rmse_deg": round(rotation_rmse_deg(R_gt, R_est), 3),
        "gyro_rot_rmse_deg": round(rotation_rmse_deg(R_gt, R_gyro), 3),
        "rot_drift_deg": round(rotation_drift_deg(R_gt, R_est), 3),
        "gyro_rot_drift_deg": round(rotation_drift_deg(R_gt, R_gyro), 3),
    }
    if case in TRANSLATING and case in CASES:
        cmp = compare(gt, est, "se3", max_dt=0.005)
        row["ate_se3_m"] = round(cmp.summary["ate"]["rmse"], 3)
        t0 = gt.t_s[0]
        if "stops" in CASES[case]:
            drift = _still_drift_m(cmp.est_aligned, CASES[case]["stops"], t0)
            row["still_drift_m"] = None if drift is None else round(drift, 4)
            drift = _still_drift_m(cmp.est_aligned, CASES[case]["stops"], t0, skip_s=LAG_S)
            row["still_drift_after_lag_m"] = None if drift is None else round(drift, 4)
            smoothed = compare(gt, read_trajectory(out / "trajectory_smoothed.txt", "tum"), "se3", max_dt=0.005)
            drift = _still_drift_m(smoothed.est_aligned, CASES[case]["stops"], t0)
            row["still_drift_smoothed_m"] = None if drift is None else round(drift, 4)
        if case.startswith("blackout"):
            row["ate_after_blackout_m"] = round(_ate_after(cmp.est_aligned, cmp.gt, t0 + sum(BLACKOUT[:2])), 3)
    return row


def main() -> int:
    """Run the cases x seeds and print one JSON row each."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", nargs="+", default=["rotation", "pan", "stops", "hover", "blackout"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds per sequence")
    parser.add_argument("--work", type=Path, default=None, help="sequences and runs go here (needed but with --score)")
    parser.add_argument("--reuse", action="store_true", help="score runs already in --work instead of rerunning")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        help="YAML overrides for the runs, as `vio run --config`",
    )
    parser.add_argument(
        "--score",
        nargs=2,
        type=Path,
        default=None,
        metavar=("SEQUENCE", "RUN"),
        help="only score a finished rotation-only run (e.g. bench/make_rotation_footage.py's)",
    )
    args = parser.parse_args()
    if args.score is not None:
        print(json.dumps(score(*args.score)))
        return 0
    global CONFIG
    CONFIG = args.config
    if args.work is None:
        print("bench_hard_motion: --work DIR is needed (or --score SEQUENCE RUN)", file=sys.stderr)
        return 2
    unknown = [c for c in args.cases if c not in CASES]
    if unknown:
        print(f"bench_hard_motion: unknown case {unknown[0]!r}; one of {', '.join(CASES)}", file=sys.stderr)
        return 2
    cases = list(args.cases) + (["blackout-control"] if "blackout" in args.cases else [])
    rows = []
    for case in dict.fromkeys(cases):
        for seed in args.seeds:
            row = run_case(args.work, case, seed, args.duration, args.reuse)
            print(json.dumps(row), flush=True)
            rows.append(row)
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

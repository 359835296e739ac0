"""Online calibration on dynamic streets (mono, MD-Net): a true camera-IMU offset or extrinsic rotation error that
the calibration file does not state, run with the calibration right (the reference), wrong with the online
estimate off, and wrong with it on; plus the right calibration with the estimate on (nothing lost).

Per run: status, ATE se3, and the estimate's error at 10 s and at the end (`report.json` `calibration.history`).
The wrong calibrations are copies of the sequence whose `cam0/sensor.yaml` alone differs (images linked).

Usage:
  python bench/bench_online_calibration.py --case offset --value 0.015 --seeds 1 2 [--duration 20] [--jobs 2]
  python bench/bench_online_calibration.py --case rotation --value 2 --seeds 1 2
(`--case rotation --value D`: D degrees about each camera axis.)
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.calib.euroc_yaml import read_euroc_camera_yaml, write_euroc_camera_yaml
from mdvio.calib.transform import extrinsic_error_T
from mdvio.datasets.euroc.reader import open_euroc
from mdvio.vio.report.run_report import Score, read_report
from mdvio.vio.report.scoring import score_run


def _vio(*args: str) -> int:
    return subprocess.run(["vio", *args], check=False, capture_output=True, text=True).returncode


def _wrong_copy(sequence: Path, out: Path, offset_s: float | None, error: tuple[float, float, float] | None) -> Path:
    """The sequence with a `cam0/sensor.yaml` that states `offset_s` and/or `T_B_C @ T_err` (images linked)."""
    if out.exists():
        shutil.rmtree(out)
    shutil.copytree(sequence, out, copy_function=lambda src, dst: Path(dst).symlink_to(Path(src).resolve()))
    yaml = out / "mav0" / "cam0" / "sensor.yaml"
    sensor = read_euroc_camera_yaml(yaml.resolve())
    yaml.unlink()
    if offset_s is not None:
        sensor.timeshift_cam_imu_s = offset_s
    if error is not None:
        sensor.T_B_C = sensor.T_B_C @ extrinsic_error_T(error)
    write_euroc_camera_yaml(yaml, sensor, comment="bench_online_calibration (a wrong calibration)")
    return out


def _run(name: str, sequence: Path, out: Path, online: list[str], truth: dict, reuse: bool) -> dict:
    done = out / "report.json"
    if reuse and not online and done.is_file() and read_report(done.read_text()).status != "running":
        code = 3 if read_report(done.read_text()).status in ("failed", "diverged") else 0  # the earlier run's
    else:
        code = _vio("run", "--sequence", str(sequence), "--out", str(out), "--overwrite", "--quiet", *online)
    report = read_report(done.read_text())
    score = report.score()
    if score is None and (out / "trajectory.txt").is_file():  # a diverged run is not scored by vio run
        scored = score_run(out / "trajectory.txt", open_euroc(sequence).groundtruth)
        score = scored if isinstance(scored, Score) else None
    row = {
        "run": name,
        "exit": code,
        "status": report.status,
        "ate_se3_m": None if score is None else round(score.se3.ate_rmse_m, 3),
        "realtime_factor": report.realtime_factor,
    }
    cal = report.calibration
    if cal is not None and cal.history:
        at_10 = min(cal.history, key=lambda h: abs(h.t_s - 10.0))
        if "offset_s" in truth:
            row["offset_error_ms_at_10s"] = round((at_10.time_offset_s - truth["offset_s"]) * 1e3, 2)
            row["offset_error_ms_end"] = round((cal.time_offset_s - truth["offset_s"]) * 1e3, 2)
            row["offset_sigma_ms_end"] = round(cal.time_offset_sigma_s * 1e3, 2)
        if "correction_deg" in truth:
            for label, deg in (("at_20s", min(cal.history, key=lambda h: abs(h.t_s - 20.0))), ("end", cal)):
                est = Rotation.from_rotvec(np.radians(deg.rotation_correction_deg))
                err = est * Rotation.from_rotvec(np.radians(truth["correction_deg"])).inv()
                row[f"rotation_error_deg_{label}"] = round(float(np.degrees(err.magnitude())), 3)
        row["beyond_prior"] = cal.beyond_prior
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--case", choices=("offset", "rotation"), required=True)
    parser.add_argument("--value", type=float, required=True, help="offset, s; or rotation error per axis, deg")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--jobs", type=int, default=2, help="runs at once")
    parser.add_argument("--work", type=Path, default=Path("runs/bench_online_calibration"))
    parser.add_argument(
        "--reuse", action="store_true", help="keep finished runs without the online estimate (their code is unchanged)"
    )
    args = parser.parse_args()
    offset = args.case == "offset"
    flag = "--estimate-time-offset" if offset else "--estimate-extrinsics"
    jobs = []
    for seed in args.seeds:
        tag = f"dynamic_s{seed}_{args.duration:g}s" + (f"_td{args.value:g}" if offset else "")
        sequence = args.work / tag
        if not (sequence / "mav0").is_dir():
            synth = ["synth", "--preset", "dynamic", "--duration", f"{args.duration:g}", "--seed", str(seed)]
            _vio(
                *synth, *(["--time-offset", str(args.value)] if offset else []), "--out", str(sequence), "--no-progress"
            )
        error = None if offset else (args.value,) * 3
        wrong = _wrong_copy(
            sequence, args.work / f"{tag}_wrong_{args.case}{args.value:g}", 0.0 if offset else None, error
        )
        if offset:
            truth = {"offset_s": args.value}
        else:  # the estimate is the correction back to the truth: Exp(c) = T_err's rotation, inverted
            R_err = extrinsic_error_T(error)[:3, :3]
            truth = {"correction_deg": list(np.degrees(Rotation.from_matrix(R_err.T).as_rotvec()))}
        base = args.work / f"run_s{seed}_{args.case}{args.value:g}"
        jobs += [
            (f"seed {seed}: calibration right", sequence, Path(f"{base}_right"), [], {}),
            (
                f"seed {seed}: right, estimate on",
                sequence,
                Path(f"{base}_right_on"),
                [flag, "on"],
                truth if offset else {"correction_deg": [0.0] * 3},
            ),
            (f"seed {seed}: wrong, estimate off", wrong, Path(f"{base}_wrong_off"), [], {}),
            (f"seed {seed}: wrong, estimate on", wrong, Path(f"{base}_wrong_on"), [flag, "on"], truth),
        ]
    with ThreadPoolExecutor(args.jobs) as pool:
        for row in pool.map(lambda job: _run(*job, reuse=args.reuse), jobs):
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()

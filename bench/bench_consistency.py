"""Does a run that goes wrong say so? Dynamic streets whose camera runs `--offset` s behind the IMU, run once with
the offset in the calibration and once with a calibration that says 0 (what a user without Kalibr has): per run
the status, the ATE, the median rotation innovation and the time the consistency watch marked
(`backend/consistency.py`). Also the real EuRoC excerpt, which must stay ok.

Usage: python bench/bench_consistency.py [--seeds 1 2 3] [--offset 0.02] [--duration 20] [--work DIR]
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
from pathlib import Path

from mdvio.shared_data import shared_data


def _vio(*args: str) -> int:
    return subprocess.run(["vio", *args], check=False, capture_output=True, text=True).returncode


def _uncalibrated_copy(sequence: Path, out: Path) -> Path:
    """The sequence with a calibration that states no time offset (the images and IMU linked, not copied)."""
    if out.exists():
        shutil.rmtree(out)
    shutil.copytree(sequence, out, copy_function=lambda src, dst: Path(dst).symlink_to(Path(src).resolve()))
    yaml = out / "mav0" / "cam0" / "sensor.yaml"
    text = yaml.read_text()
    yaml.unlink()
    yaml.write_text(re.sub(r"timeshift_cam_imu:.*", "timeshift_cam_imu: 0.0", text))
    return out


def _row(name: str, sequence: Path, out: Path) -> dict:
    code = _vio("run", "--sequence", str(sequence), "--out", str(out), "--overwrite", "--quiet")
    report = json.loads((out / "report.json").read_text())
    backend = report.get("backend") or {}
    ate = None
    gt = sequence / "mav0" / "state_groundtruth_estimate0" / "data.csv"  # at the IMU's rate: any offset associates
    gt = gt if gt.is_file() else sequence / "groundtruth.txt"
    if gt.is_file():
        ev = out / "eval"
        _vio("eval", "--gt", str(gt), "--est", str(out / "trajectory.txt"), "--align", "se3", "--out", str(ev))
        summary = ev / "eval.json"
        ate = json.loads(summary.read_text())["ate"]["rmse"] if summary.is_file() else None
    return {
        "run": name,
        "exit": code,
        "status": report.get("status"),
        "ate_se3_m": None if ate is None else round(ate, 3),
        "rotation_innovation_deg_median": backend.get("rotation_innovation_deg_median"),
        "inconsistent_s": backend.get("inconsistent_s"),
        "first_inconsistent_s": (backend.get("inconsistent") or [[None]])[0][0],
        "failure_reason": report.get("failure_reason"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--offset", type=float, default=0.02, help="camera-IMU offset of the streets, s")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--work", type=Path, default=Path("runs/bench_consistency"))
    args = parser.parse_args()
    rows = [_row("euroc_v101_micro", Path(shared_data("euroc_v101_micro")), args.work / "euroc")]
    for seed in args.seeds:
        sequence = args.work / f"dynamic_s{seed}_td{args.offset:g}"
        if not (sequence / "mav0").is_dir():
            synth = ["synth", "--preset", "dynamic", "--duration", f"{args.duration:g}", "--seed", str(seed)]
            _vio(*synth, "--time-offset", str(args.offset), "--out", str(sequence), "--no-progress")
        rows.append(_row(f"seed {seed}, offset stated", sequence, args.work / f"run_s{seed}_stated"))
        blind = _uncalibrated_copy(sequence, args.work / f"dynamic_s{seed}_blind")
        rows.append(_row(f"seed {seed}, calibration says 0", blind, args.work / f"run_s{seed}_blind"))
    for row in rows:
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()

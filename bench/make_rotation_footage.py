"""Make rotation-only footage from a real EuRoC excerpt of a standing camera.

Prints how still the source stood and how much of the warped view it does not see; with `--run`, also
`vio run`s the footage and scores it with `vio eval`.

    python bench/make_rotation_footage.py --source ../shared/data/euroc_v101_micro --out rot/ --duration 60 --seed 1
        [--style rotation|pan] [--run RUN_DIR]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.datasets.synthetic.hard_motion import ROTATION_STYLES
from mdvio.datasets.synthetic.warped_rotation import (
    RotationWarp,
    SourceRig,
    generate_warped_rotation,
    outside_share,
    read_source,
    rotation_trajectory,
    source_motion,
    source_views,
    virtual_camera,
)
from mdvio.errors import MdvioError

STATIC_START_S = 1.5


def outside_shares(rig: SourceRig, style: str, duration_s: float, seed: int) -> np.ndarray:
    """The share of each frame's pixels the source does not see (as `generate_warped_rotation` makes them)."""
    traj = rotation_trajectory(rig, style, duration_s, seed, STATIC_START_S)
    warp = RotationWarp(virtual_camera(rig.camera), rig.camera)
    t_s = np.arange(int(np.floor(duration_s * rig.rate_hz + 1e-9)) + 1) / rig.rate_hz
    return np.array([outside_share(*warp.maps(R), rig.camera) for R in source_views(rig, traj, t_s)[1]])


def run_and_score(sequence: Path, run_dir: Path) -> None:
    """`vio run` the footage, then `vio eval` its trajectory; print the report's status, resets and failures."""
    vio = [sys.executable, "-m", "mdvio.vio.cli"]
    rc = subprocess.run([*vio, "run", "--sequence", str(sequence), "--out", str(run_dir)], check=False).returncode
    print(f"vio run: exit {rc}")
    report_path = run_dir / "report.json"
    if not report_path.is_file():
        print("vio run: no report.json")
        return
    report = json.loads(report_path.read_text())
    backend = report.get("backend", {})
    print(f"status {report.get('status')!r}, failure_reason {report.get('failure_reason')!r}")
    failures = backend.get("failures") or []
    kinds = Counter(f"{f['kind']} -> {f['action']}" for f in failures)
    print(f"backend.resets {backend.get('resets')!r}, backend.failures {len(failures)}: {dict(kinds)}")
    for failure in failures[:5]:
        print(f"  t {failure['t_s']:.2f} s {failure['kind']}: {failure['detail']}")
    if (run_dir / "trajectory.txt").is_file():
        gt, est = sequence / "groundtruth.txt", run_dir / "trajectory.txt"
        subprocess.run([*vio, "eval", "--gt", str(gt), "--est", str(est)], check=False)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", type=Path, required=True, help="EuRoC/ASL folder of a standing camera")
    parser.add_argument("--out", type=Path, required=True, help="output folder (must be empty or absent)")
    parser.add_argument("--duration", type=float, default=60.0, help="footage length in seconds")
    parser.add_argument("--seed", type=int, default=1, help="seeds the motion and the IMU noise")
    parser.add_argument("--style", choices=ROTATION_STYLES, default="rotation", help="smooth turns, or with whip pans")
    parser.add_argument("--run", type=Path, default=None, help="also `vio run` the footage into this folder")
    args = parser.parse_args()
    try:
        if not args.duration > 0:
            raise MdvioError(f"--duration {args.duration}: must be > 0 seconds")
        if args.out.exists() and (not args.out.is_dir() or any(args.out.iterdir())):
            raise MdvioError(f"--out {args.out}: exists and is not an empty folder")
        rig = read_source(args.source)
    except MdvioError as err:
        print(f"make_rotation_footage: error: {err}", file=sys.stderr)
        return 2
    moved_m, turned_deg = source_motion(rig)
    print(f"source: cam0 centre within {moved_m * 1e3:.1f} mm, orientation within {turned_deg:.2f} deg of its mean")
    own_turn_deg = np.degrees(Rotation.from_matrix(rig.R_Sj_S0).magnitude())
    print(f"source: its images turn up to {own_turn_deg.max():.3f} deg from the first (taken out by the warp)")
    generate_warped_rotation(args.source, args.out, args.duration, args.seed, args.style, STATIC_START_S)
    shares = outside_shares(rig, args.style, args.duration, args.seed)
    print(
        f"outside the source image: {shares.mean():.1%} of all pixels; frames with any {np.mean(shares > 0):.1%}, "
        f"over half {np.mean(shares > 0.5):.1%}, all {np.mean(shares >= 1.0):.1%}; worst frame {shares.max():.1%}"
    )
    if args.run is not None:
        run_and_score(args.out, args.run)
    return 0


if __name__ == "__main__":
    sys.exit(main())

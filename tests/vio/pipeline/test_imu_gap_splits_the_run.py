"""A hole in the IMU longer than `IMU_SPLIT_GAP_S` splits the run: the estimator never integrates across it, the
report says where, and the poses on either side stay sound (the standing MAV of the real excerpt)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from mdvio.backend.imu_gaps import imu_gap_between
from mdvio.datasets.euroc.reader import open_euroc
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.types import ImuBatch
from mdvio.vio.cli import main
from tests.helpers import shared_path

HOLE_S = (1.0, 4.0)  # after the first frame: a 3 s hole, the static start before it


def _with_imu_hole(tmp_path: Path) -> tuple[Path, int, int]:
    src, dst = shared_path("euroc_v101_micro"), tmp_path / "seq"
    for sensor in ("cam0", "imu0"):
        (dst / "mav0" / sensor).mkdir(parents=True)
        shutil.copy(src / "mav0" / sensor / "sensor.yaml", dst / "mav0" / sensor / "sensor.yaml")
    shutil.copy(src / "mav0" / "cam0" / "data.csv", dst / "mav0" / "cam0" / "data.csv")
    os.symlink(src / "mav0" / "cam0" / "data", dst / "mav0" / "cam0" / "data")
    shutil.copy(src / "groundtruth.txt", dst / "groundtruth.txt")
    t0 = open_euroc(src).frames(0)[0].t_ns
    cut = (t0 + int(HOLE_S[0] * 1e9), t0 + int(HOLE_S[1] * 1e9))
    lines = (src / "mav0" / "imu0" / "data.csv").read_text().splitlines()
    kept = [ln for ln in lines if ln.startswith("#") or not cut[0] <= int(ln.split(",")[0]) < cut[1]]
    (dst / "mav0" / "imu0" / "data.csv").write_text("\n".join(kept) + "\n")
    return dst, *cut


def test_imu_gap_between_finds_only_holes_longer_than_the_limit():
    t_ns = np.array([0, 5, 10, 400, 405], dtype=np.int64) * 1_000_000
    imu = ImuBatch(t_ns, np.zeros((5, 3)), np.zeros((5, 3)))
    limit = 200_000_000
    assert imu_gap_between(imu, 0, 8_000_000, limit) is None
    assert imu_gap_between(imu, 6_000_000, 402_000_000, limit) == (10_000_000, 400_000_000)
    assert imu_gap_between(imu, 100_000_000, 200_000_000, limit) == (10_000_000, 400_000_000)  # inside the hole
    assert imu_gap_between(imu, 401_000_000, 900_000_000, limit) is None  # after the last sample: nothing to split


def test_the_reader_lists_the_hole_that_splits_the_run(tmp_path):
    seq_dir, start, end = _with_imu_hole(tmp_path)
    seq = open_euroc(seq_dir)
    assert seq.warnings["imu0.split_gap"] == 1
    assert seq.streams is not None and len(seq.streams.imu_gaps) == 1
    before, after = seq.streams.imu_gaps[0]
    assert before < start and after >= end


@pytest.mark.slow
def test_a_3s_imu_hole_splits_the_run_and_its_poses_stay_sound(tmp_path):
    seq_dir, start, end = _with_imu_hole(tmp_path)
    out = tmp_path / "run"
    assert main(["run", "--sequence", str(seq_dir), "--out", str(out), "--quiet"]) == 0
    report = json.loads((out / "report.json").read_text())
    health = report["health"]
    assert report["status"] == "ok"
    assert len(health["imu_splits"]) == 1 and health["frames_skipped"]["in_imu_gap"] > 0
    t_s = read_trajectory(out / "trajectory.txt", "tum").t_s
    assert len(t_s) > 0 and not np.any((t_s > start * 1e-9) & (t_s < end * 1e-9))  # nothing invented in the hole
    assert report["eval"]["se3"]["ate_rmse_m"] < 0.1

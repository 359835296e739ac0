"""`vio run --sequence FILE.csv --out DIR` on the real eqvio file: trajectory.txt, report.json, interrupts."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest

from mdvio.datasets.track_file import bundled_eqvio_path
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.cli import main
from mdvio.vio.pipeline.track_replay import run_track_file
from mdvio.vio.report.run_report import report_schema


@pytest.fixture(scope="module")
def eqvio_path():
    path = bundled_eqvio_path()
    if not path.exists():
        pytest.skip(f"gtsam wheel has no {path}")
    return path


def test_vio_run_writes_trajectory_and_report(eqvio_path, tmp_path, capsys):
    assert main(["run", "--sequence", str(eqvio_path), "--out", str(tmp_path), "--quiet"]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    traj = read_trajectory(tmp_path / "trajectory.txt")
    assert report["status"] == "ok"
    assert len(traj.t_s) == report["poses_written"] > 550  # 601 frames, minus the 0.5 s static init window
    assert np.all(np.diff(traj.t_s) > 0)
    backend = report["backend"]
    assert backend["init_mode"] == "static" and backend["resets"] == 0
    for key in ("keyframes", "window_keyframes_median", "backend_ms_median", "backend_ms_p95", "init_t_s"):
        assert key in backend
    assert backend["backend_ms_p95"] >= backend["backend_ms_median"] > 0
    assert "poses" in capsys.readouterr().out
    smoothed = read_trajectory(tmp_path / "trajectory_smoothed.txt")
    assert len(smoothed.t_s) == report["smoothed_poses_written"] == backend["keyframes"] > 200  # one per keyframe
    assert set(smoothed.t_s) <= set(traj.t_s)
    jsonschema.validate(report, report_schema())  # a replay's report is a report too


def test_interrupted_run_keeps_its_poses(eqvio_path, tmp_path):
    def interrupt_at_100(state):
        if interrupt_at_100.n == 100:
            raise KeyboardInterrupt
        interrupt_at_100.n += 1

    interrupt_at_100.n = 0
    with pytest.raises(KeyboardInterrupt):
        run_track_file(eqvio_path, tmp_path, progress=False, on_pose=interrupt_at_100)
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["status"] == "interrupted"
    traj = read_trajectory(tmp_path / "trajectory.txt")
    assert len(traj.t_s) == report["poses_written"] == 101
    # The window's keyframes are written smoothed on the way out too: every keyframe so far has its line.
    smoothed = read_trajectory(tmp_path / "trajectory_smoothed.txt")
    assert len(smoothed.t_s) == report["smoothed_poses_written"] == report["backend"]["keyframes"] > 0
    assert smoothed.t_s[-1] <= traj.t_s[-1]


def test_folder_without_mav0_is_a_clear_user_error(tmp_path, capsys):
    assert main(["run", "--sequence", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    assert "mav0" in capsys.readouterr().err


def test_missing_file_is_a_clear_user_error(tmp_path, capsys):
    assert main(["run", "--sequence", str(tmp_path / "none.csv"), "--out", str(tmp_path / "out")]) == 2
    assert "none.csv" in capsys.readouterr().err

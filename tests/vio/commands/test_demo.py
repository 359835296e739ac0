"""The README's main job: `vio demo` synthesises, runs and scores a dynamic street sequence."""

import json

import pytest

from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.cli import main

pytestmark = pytest.mark.slow  # the second CI tier: minutes of training or whole runs


def test_demo_runs_the_main_job(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--duration", "5", "--no-progress"]) == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "eval" / "eval.json").read_text())
    report = json.loads((tmp_path / "run" / "report.json").read_text())
    assert report["status"] == "ok" and report["frames"] == 101
    assert summary["pairs"] == len(read_trajectory(tmp_path / "run" / "trajectory.txt")) > 50
    assert f"ATE RMSE (posyaw): {summary['ate']['rmse']:.3f} m" in out
    # A 5 s hand-held street walk: the estimate must follow it to well under its path length.
    assert summary["ate"]["rmse"] < 0.1 * summary["path_length_m"]
    assert (tmp_path / "eval" / "trajectory_top.png").exists()

"""Run outputs survive every way a run can end: normal exit, Ctrl-C, SIGTERM, a crash."""

import json
import os
import signal

import numpy as np
import pytest

from mdvio.eval.trajectory_io import read_trajectory
from mdvio.types import StateEstimate
from mdvio.vio.report.output import RunOutput
from mdvio.vio.report.run_report import RunReport
from mdvio.vio.report.stage_times import StageTimes


def _state(k: int) -> StateEstimate:
    T = np.eye(4)
    T[:3, 3] = [k * 0.1, 0.0, 0.0]
    return StateEstimate(t_ns=1_000_000_000 + k * 50_000_000, T_W_B=T)


def _run(out_dir, stop) -> None:
    with RunOutput(out_dir, RunReport(sequence="test", frames=10)) as out:
        for k in range(5):
            out.write(_state(k))
        if stop is not None:
            stop()


def _sigterm() -> None:
    os.kill(os.getpid(), signal.SIGTERM)


def _ctrl_c() -> None:
    raise KeyboardInterrupt


def _crash() -> None:
    raise RuntimeError("solver blew up")


@pytest.mark.parametrize(
    ("stop", "status"),
    [
        (None, "ok"),
        (_ctrl_c, "interrupted"),
        (_sigterm, "interrupted"),
        (_crash, "crashed: RuntimeError: solver blew up"),
    ],
)
def test_poses_and_report_survive(tmp_path, stop, status):
    before = signal.getsignal(signal.SIGTERM)
    try:
        _run(tmp_path, stop)
    except (KeyboardInterrupt, RuntimeError):
        assert stop is not None
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["status"].startswith(status) and report["poses_written"] == 5 and report["frames"] == 10
    traj = read_trajectory(tmp_path / "trajectory.txt")
    np.testing.assert_allclose(traj.p[:, 0], np.arange(5) * 0.1, atol=1e-9)
    assert signal.getsignal(signal.SIGTERM) == before  # the handler is restored


def test_stage_times_summary():
    times = StageTimes()
    for ms in (1.0, 2.0, 3.0, 4.0, 100.0):
        times.add("fast", ms)
    with times.stage("backend"):
        pass
    summary = times.summary()
    assert summary["fast"].median_ms == 3.0 and summary["fast"].count == 5
    assert summary["fast"].p95_ms == pytest.approx(np.percentile([1, 2, 3, 4, 100], 95))
    assert summary["backend"].count == 1 and times.current == "backend"

"""The backend child process: same trajectory as inline, errors reach the caller, a clean stop."""

import json
import os
import signal
import time

import numpy as np
import pytest

from mdvio.backend.config import BackendConfig
from mdvio.backend.report import BackendUnavailable
from mdvio.datasets.euroc.reader import open_euroc
from mdvio.errors import MdvioError
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.types import FrameObservations
from mdvio.vio.config import PipelineConfig
from mdvio.vio.pipeline import frame_loop as pipeline
from mdvio.vio.pipeline.backend_worker import BackendWorker
from mdvio.vio.pipeline.frame_loop import run_sequence


def _config(backend_process: bool) -> PipelineConfig:
    config = PipelineConfig()
    config.frontend.classification.classifier, config.frontend.verification.descriptor = "oracle", "orb"
    config.run.progress = False
    config.run.backend_process = backend_process
    return config


def test_backend_process_gives_the_inline_trajectory(synthetic_dynamic_3s, tmp_path):
    reports = {
        mode: run_sequence(synthetic_dynamic_3s, tmp_path / mode, _config(mode == "process"))
        for mode in ("process", "inline")
    }
    process, inline = ((tmp_path / m / "trajectory.txt").read_text() for m in ("process", "inline"))
    assert process == inline and len(process.splitlines()) > 40  # bit-identical poses, most of the 61 frames
    assert reports["process"].backend.keyframes == reports["inline"].backend.keyframes > 10


def test_backend_errors_reach_the_caller_and_the_child_serves_on(synthetic_dynamic_3s):
    seq = open_euroc(synthetic_dynamic_3s)
    worker = BackendWorker(seq.cam0.T_B_C, seq.cam0.camera.fx, seq.imu_sensor.noise, BackendConfig(), seq.imu)
    try:
        t_ns = seq.frames(0)[0].t_ns
        worker.submit("not a frame")  # the estimator raises AttributeError in the child
        with pytest.raises(MdvioError, match="backend failed: AttributeError"):
            worker.collect()
        assert worker.n_pending == 0
        worker.submit(FrameObservations(t_ns + 50_000_000, np.arange(3), np.zeros((3, 2))))
        states, ms, smoothed, _, _ = worker.collect()
        assert states == smoothed == [] and ms >= 0  # still before initialization: no pose, but the child answered
        assert worker.report().keyframes == 0
    finally:
        worker.close()
    assert not worker._process.is_alive()


def test_a_killed_backend_is_an_error_not_a_hang(synthetic_dynamic_3s):
    seq = open_euroc(synthetic_dynamic_3s)
    worker = BackendWorker(seq.cam0.T_B_C, seq.cam0.camera.fx, seq.imu_sensor.noise, BackendConfig(), seq.imu)
    try:
        worker._process.kill()
        worker._process.join(timeout=10)
        worker._pending.append(None)  # as if a frame had been sent just before the child died
        with pytest.raises(MdvioError, match="backend process ended"):
            worker.collect()
        assert worker.n_pending == 0 and isinstance(worker.report(), BackendUnavailable)
        with pytest.raises(MdvioError, match="backend process ended"):
            worker.submit(FrameObservations(seq.frames(0)[0].t_ns, np.arange(3), np.zeros((3, 2))))
    finally:
        worker.close()


def test_report_with_frames_in_flight_says_so(synthetic_dynamic_3s):
    seq = open_euroc(synthetic_dynamic_3s)
    worker = BackendWorker(
        seq.cam0.T_B_C, seq.cam0.camera.fx, seq.imu_sensor.noise, BackendConfig(), seq.imu, separate_process=False
    )
    worker.submit(FrameObservations(seq.frames(0)[0].t_ns, np.arange(3), np.zeros((3, 2))))
    assert worker.report() == BackendUnavailable("1 frames still pending")  # a failed run's report is still written
    worker.collect()
    assert worker.report().keyframes == 0


def test_a_hung_backend_is_stopped_not_waited_for(synthetic_dynamic_3s):
    seq = open_euroc(synthetic_dynamic_3s)
    worker = BackendWorker(seq.cam0.T_B_C, seq.cam0.camera.fx, seq.imu_sensor.noise, BackendConfig(), seq.imu)
    try:
        os.kill(worker._process.pid, signal.SIGSTOP)  # alive, never answers
        worker.submit(FrameObservations(seq.frames(0)[0].t_ns, np.arange(3), np.zeros((3, 2))))
        tic = time.monotonic()
        with pytest.raises(MdvioError, match="gave no answer in 2 s"):
            worker.collect(timeout_s=2.0)
        # the 2 s asked for, not the default 120 s (slack for a loaded machine)
        assert 2.0 <= time.monotonic() - tic < 30.0 and worker.n_pending == 0
        worker._process.join(timeout=5)
        assert not worker._process.is_alive()
        assert worker.report() == BackendUnavailable("backend process was stopped") and worker.finish() == []
    finally:
        worker.close()


class _SignalWhile:
    """The worker's pipe end, with a SIGINT landing just after one `send` or `recv`."""

    def __init__(self, conn, method: str) -> None:
        self._conn, self._method = conn, method

    def __getattr__(self, name: str):
        attr = getattr(self._conn, name)
        if name != self._method:
            return attr

        def interrupted(*args):
            result = attr(*args)
            os.kill(os.getpid(), signal.SIGINT)  # before the caller could note that the message went
            return result

        return interrupted


@pytest.mark.parametrize("method", ["send", "recv"])
def test_an_interrupt_mid_message_keeps_the_pipe_in_step(synthetic_dynamic_3s, method):
    seq = open_euroc(synthetic_dynamic_3s)
    worker = BackendWorker(seq.cam0.T_B_C, seq.cam0.camera.fx, seq.imu_sensor.noise, BackendConfig(), seq.imu)
    t_ns = seq.frames(0)[0].t_ns
    obs = [FrameObservations(t_ns + k * 50_000_000, np.arange(3), np.zeros((3, 2))) for k in range(2)]
    try:
        if method == "recv":
            worker.submit(obs[0])
        real, worker._conn = worker._conn, _SignalWhile(worker._conn, method)
        with pytest.raises(KeyboardInterrupt):
            worker.submit(obs[0]) if method == "send" else worker.collect()
        worker._conn = real
        assert worker.n_pending == 1  # the frame went whole (send), or its reply was read whole and kept (recv)
        worker.submit(obs[1])
        assert [worker.collect(timeout_s=10.0)[0] for _ in range(2)] == [[], []]  # both answered, in order
        assert worker.report(timeout_s=10.0).keyframes == 0
    finally:
        worker.close()


def test_an_interrupt_ends_the_run_even_when_the_backend_hangs(synthetic_dynamic_3s, tmp_path, monkeypatch):
    monkeypatch.setattr(pipeline, "_INTERRUPTED_WAIT_S", 2.0)
    step, interrupted_at = pipeline._Loop.step, []

    def step_then_freeze(loop, *args) -> None:
        step(loop, *args)
        if loop.counts["frames_processed"] == 40:
            os.kill(loop.backend._process.pid, signal.SIGSTOP)  # the frames still in flight never come back
            interrupted_at.append(time.monotonic())
            raise KeyboardInterrupt

    monkeypatch.setattr(pipeline._Loop, "step", step_then_freeze)
    with pytest.raises(KeyboardInterrupt):
        run_sequence(synthetic_dynamic_3s, tmp_path, _config(backend_process=True))
    assert time.monotonic() - interrupted_at[0] < 12.0  # the 2 s wait, then out (the default waits 15 s)
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["status"] == "interrupted" and report["frames_processed"] == 40
    assert "unavailable" in report["backend"]
    poses = read_trajectory(tmp_path / "trajectory.txt")
    assert len(poses) == report["poses_written"] and 0 < len(poses) <= 40 - 3  # the 3 frames in flight are lost

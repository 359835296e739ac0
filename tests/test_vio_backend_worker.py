"""The backend child process: same trajectory as inline, errors reach the caller, a clean stop."""

import numpy as np
import pytest

from backend.config import BackendConfig
from datasets.euroc import open_euroc
from vio.backend_worker import BackendWorker
from vio.config import PipelineConfig
from vio.errors import MdvioError
from vio.pipeline import run_sequence
from vio.types import FrameObservations


def _config(backend_process: bool) -> PipelineConfig:
    config = PipelineConfig()
    config.run.classifier, config.frontend.descriptor, config.run.progress = "oracle", "orb", False
    config.run.backend_process = backend_process
    return config


def test_backend_process_gives_the_inline_trajectory(synthetic_dynamic_3s, tmp_path):
    reports = {
        mode: run_sequence(synthetic_dynamic_3s, tmp_path / mode, _config(mode == "process"))
        for mode in ("process", "inline")
    }
    process, inline = ((tmp_path / m / "trajectory.txt").read_text() for m in ("process", "inline"))
    assert process == inline and len(process.splitlines()) > 40  # bit-identical poses, most of the 61 frames
    assert reports["process"]["backend"]["keyframes"] == reports["inline"]["backend"]["keyframes"] > 10


def test_backend_errors_reach_the_caller_and_the_child_serves_on(synthetic_dynamic_3s):
    seq = open_euroc(synthetic_dynamic_3s)
    worker = BackendWorker(seq.cam0.T_B_C, seq.imu_sensor.noise, BackendConfig(), seq.imu)
    try:
        t_ns = seq.frames(0)[0].t_ns
        worker.submit("not a frame")  # the estimator raises AttributeError in the child
        with pytest.raises(MdvioError, match="backend failed: AttributeError"):
            worker.collect()
        assert worker.n_pending == 0
        worker.submit(FrameObservations(t_ns + 50_000_000, np.arange(3), np.zeros((3, 2))))
        states, ms, smoothed = worker.collect()
        assert states == smoothed == [] and ms >= 0  # still before initialization: no pose, but the child answered
        assert worker.report()["keyframes"] == 0
    finally:
        worker.close()
    assert not worker._process.is_alive()


def test_a_killed_backend_is_an_error_not_a_hang(synthetic_dynamic_3s):
    seq = open_euroc(synthetic_dynamic_3s)
    worker = BackendWorker(seq.cam0.T_B_C, seq.imu_sensor.noise, BackendConfig(), seq.imu)
    try:
        worker._process.kill()
        worker._process.join(timeout=10)
        worker._pending.append(None)  # as if a frame had been sent just before the child died
        with pytest.raises(MdvioError, match="backend process ended"):
            worker.collect()
        assert worker.n_pending == 0 and "unavailable" in worker.report()
        with pytest.raises(MdvioError, match="backend process ended"):
            worker.submit(FrameObservations(seq.frames(0)[0].t_ns, np.arange(3), np.zeros((3, 2))))
    finally:
        worker.close()


def test_report_with_frames_in_flight_says_so(synthetic_dynamic_3s):
    seq = open_euroc(synthetic_dynamic_3s)
    worker = BackendWorker(seq.cam0.T_B_C, seq.imu_sensor.noise, BackendConfig(), seq.imu, separate_process=False)
    worker.submit(FrameObservations(seq.frames(0)[0].t_ns, np.arange(3), np.zeros((3, 2))))
    assert worker.report() == {"unavailable": "1 frames still pending"}  # a failed run's report is still written
    worker.collect()
    assert worker.report()["keyframes"] == 0

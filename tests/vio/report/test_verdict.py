"""The verdict of a finished run: no pose, a divergence never recovered from, or vision and IMU disagreeing to the
end or for most of the run are not "ok"; a stretch of disagreement the run recovered from is reported, not failed."""

from __future__ import annotations

from mdvio.backend.report import BackendFailure, BackendReport, BackendUnavailable
from mdvio.vio.report.run_report import RunReport
from mdvio.vio.report.verdict import run_verdict


def _backend(**changes) -> BackendReport:
    fields = dict(
        keyframes=100, window_keyframes_median=25.0, smart_factors_median=150.0, backend_ms_median=50.0,
        backend_ms_p95=80.0, lag_s=2.5, init_mode="moving", init_t_s=1.5, init_attempts_moving=1,
        zero_velocity_keyframes=0, outlier_observations=0, smoothed_keyframes=100, failures=[], resets=0,
        frames_in_imu_gap=0, initialized_at_end=True, rotation_innovation_deg_median=0.03, inconsistent=[],
        inconsistent_s=0.0, inconsistent_share=0.0, inconsistent_at_end=False, mostly_inconsistent=False,
    )  # fmt: skip
    return BackendReport(**(fields | changes))


def _report(backend, poses: int = 200) -> RunReport:
    return RunReport(sequence="s", frames=200, frames_processed=200, poses_written=poses, backend=backend)


def test_a_clean_run_and_a_recovered_stretch_are_ok():
    assert run_verdict(_report(_backend())) is None
    recovered = _backend(inconsistent=[[5.0, 7.5]], inconsistent_s=2.5, rotation_innovation_deg_median=0.05)
    assert run_verdict(_report(recovered)) is None


def test_disagreement_to_the_end_is_a_divergence_naming_the_calibration():
    failure = run_verdict(_report(_backend(inconsistent=[[3.5, 20.0]], inconsistent_s=16.5, inconsistent_at_end=True)))
    assert failure is not None and failure.status == "diverged"
    assert "from t=3.5 s to the end" in failure.reason and "time offset" in failure.reason


def test_disagreement_most_of_the_run_is_a_divergence_even_if_it_ends_agreeing():
    flicker = [[3.5, 9.0], [9.5, 16.0]]
    backend = _backend(inconsistent=flicker, inconsistent_s=12.0, inconsistent_share=0.75, mostly_inconsistent=True)
    failure = run_verdict(_report(backend))
    assert failure is not None and failure.status == "diverged"
    assert "for 75% of the run" in failure.reason and "--estimate-time-offset on" in failure.reason


def test_no_pose_and_an_unrecovered_divergence_fail():
    assert "backend gave no answer" in run_verdict(_report(BackendUnavailable("gone"), poses=0)).reason
    diverged = _backend(initialized_at_end=False, failures=[BackendFailure(9.0, "divergence", "speed 31 m/s", "x")])
    failure = run_verdict(_report(diverged))
    assert failure.status == "diverged" and "t=9.0 s (speed 31 m/s)" in failure.reason

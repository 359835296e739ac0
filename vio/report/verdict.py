"""Whether a finished run estimated anything usable: a run with no pose, or one whose estimate diverged (or whose
vision and IMU disagreed, `backend/consistency.py`) and never recovered, is not "ok" (`EstimateFailedError`, status
`failed` / `diverged`)."""

from __future__ import annotations

from mdvio.backend.report import BackendUnavailable
from mdvio.errors import EstimateFailedError
from mdvio.vio.report.run_report import RunReport


def run_verdict(report: RunReport) -> EstimateFailedError | None:
    """The failure the report of a finished run shows, or None when its estimate is usable."""
    backend = report.backend_report
    if report.poses_written == 0:
        processed = report.frames_processed or 0
        if processed == 0:
            why = (
                f"none of the {report.frames} frames could be used ({report.undecodable_images or 0} undecodable, "
                f"{report.wrong_size_images or 0} of another size than the calibration)"
            )
        elif isinstance(report.backend, BackendUnavailable):
            why = f"the backend gave no answer ({report.backend.unavailable})"
        else:
            why = f"the estimator never initialised in {processed} frames"
        return EstimateFailedError("failed", f"no pose estimated: {why}")
    failures = backend.failures if backend is not None else []
    if backend is not None and not backend.initialized_at_end and failures and failures[-1].kind == "divergence":
        last = failures[-1]
        return EstimateFailedError(
            "diverged", f"the estimate diverged at t={last.t_s} s ({last.detail}) and never recovered"
        )
    if backend is not None and (backend.inconsistent_at_end or backend.mostly_inconsistent):
        when = (
            f"from t={backend.inconsistent[-1][0]} s to the end"
            if backend.inconsistent_at_end
            else f"for {backend.inconsistent_share:.0%} of the run"
        )
        return EstimateFailedError(
            "diverged",
            f"vision and the IMU disagree {when} (the updates correct the IMU's rotation by "
            f"{backend.rotation_innovation_deg_median} deg a keyframe, a consistent run by hundredths): check the "
            "camera-IMU time offset (timeshift_cam_imu) and extrinsics, or let the run estimate them "
            "(--estimate-time-offset on, --estimate-extrinsics on)",
        )
    return None

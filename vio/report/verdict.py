"""Whether a finished run estimated anything usable: a run with no pose, or one whose estimate diverged and never
recovered, is not "ok" (`EstimateFailedError`, status `failed` / `diverged`)."""

from __future__ import annotations

from mdvio.errors import EstimateFailedError


def run_verdict(report: dict) -> EstimateFailedError | None:
    """The failure the report of a finished run shows, or None when its estimate is usable."""
    frames = report.get("frames", 0)
    backend = report.get("backend") or {}
    if report.get("poses_written", 0) == 0:
        processed = report.get("frames_processed", 0)
        if processed == 0:
            why = (
                f"none of the {frames} frames could be used ({report.get('undecodable_images', 0)} undecodable, "
                f"{report.get('wrong_size_images', 0)} of another size than the calibration)"
            )
        elif "unavailable" in backend:
            why = f"the backend gave no answer ({backend['unavailable']})"
        else:
            why = f"the estimator never initialised in {processed} frames"
        return EstimateFailedError("failed", f"no pose estimated: {why}")
    failures = backend.get("failures") or []
    if backend.get("initialized_at_end") is False and failures and failures[-1]["kind"] == "divergence":
        last = failures[-1]
        return EstimateFailedError(
            "diverged", f"the estimate diverged at t={last['t_s']} s ({last['detail']}) and never recovered"
        )
    return None

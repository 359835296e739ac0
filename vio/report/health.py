"""The report's `health` section: what a script reads to tell a clean run from one that went on through trouble
(input repairs by kind, skipped frames, resets, IMU gaps that split the run)."""

from __future__ import annotations

from collections import Counter

from mdvio.datasets.sequence import Sequence


def run_health(seq: Sequence, counts: Counter, backend: dict) -> dict:
    """`health` for report.json from the checked sequence, the pipeline's frame counts and the backend's report."""
    failures = backend.get("failures") or []
    return {
        "input_warnings": dict(sorted(seq.warnings.items())),
        "streams": seq.streams.as_dict() if seq.streams is not None else None,
        "frames_skipped": {
            "undecodable_image": counts["undecodable_image"],
            "wrong_size_image": counts["wrong_size_image"],
            "in_imu_gap": backend.get("frames_in_imu_gap", 0),
        },
        "resets": backend.get("resets", 0),
        "imu_splits": [{"t_s": e["t_s"], "detail": e["detail"]} for e in failures if e["kind"] == "imu_gap"],
        "divergences": sum(e["kind"] == "divergence" for e in failures),
    }

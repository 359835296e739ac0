"""The report's `health` section: what a script reads to tell a clean run from one that went on through trouble
(input repairs by kind, skipped frames, resets, IMU gaps that split the run)."""

from __future__ import annotations

from collections import Counter

from mdvio.backend.report import BackendReport, BackendUnavailable
from mdvio.datasets.sequence import Sequence
from mdvio.vio.report.run_report import FramesSkipped, Health, ImuSplit


def run_health(seq: Sequence, counts: Counter, backend: BackendReport | BackendUnavailable) -> Health:
    """`health` for report.json from the checked sequence, the pipeline's frame counts and the backend's report."""
    failures = backend.failures if isinstance(backend, BackendReport) else []
    return Health(
        input_warnings=dict(sorted(seq.warnings.items())),
        streams=seq.streams.as_dict() if seq.streams is not None else None,
        frames_skipped=FramesSkipped(
            undecodable_image=counts["undecodable_image"],
            wrong_size_image=counts["wrong_size_image"],
            in_imu_gap=backend.frames_in_imu_gap if isinstance(backend, BackendReport) else 0,
        ),
        resets=backend.resets if isinstance(backend, BackendReport) else 0,
        imu_splits=[ImuSplit(e.t_s, e.detail) for e in failures if e.kind == "imu_gap"],
        divergences=sum(e.kind == "divergence" for e in failures),
    )

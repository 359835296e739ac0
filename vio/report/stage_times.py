"""Per-stage wall-clock timing of the pipeline (decode, MD-Net, FAST, tracking, RANSAC, backend)."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from mdvio.timing import timed
from mdvio.vio.report.run_report import StageTime


class StageTimes:
    """Collects one duration per stage per frame; summarises as median / p95 milliseconds."""

    def __init__(self) -> None:
        self._ms: dict[str, list[float]] = defaultdict(list)
        self.current = "start"

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time the body of a `with` block as stage `name`."""
        self.current = name
        block: dict[str, float] = {}
        try:
            with timed(block, name):
                yield
        finally:
            self._ms[name].append(block[name])

    def add(self, name: str, ms: float) -> None:
        """Record a duration measured elsewhere (e.g. inside the frontend)."""
        self._ms[name].append(float(ms))

    def summary(self) -> dict[str, StageTime]:
        """Each stage's median, p95 and mean milliseconds, total seconds and count."""
        out = {}
        for name, values in self._ms.items():
            v = np.asarray(values)
            out[name] = StageTime(
                median_ms=round(float(np.median(v)), 3),
                p95_ms=round(float(np.percentile(v, 95)), 3),
                mean_ms=round(float(v.mean()), 3),
                total_s=round(float(v.sum()) / 1e3, 3),
                count=len(v),
            )
        return out

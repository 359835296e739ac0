"""Whether vision and the IMU agree: a run that goes wrong must say so, long before its speed or biases leave the
physical range (`recovery.divergence_reason`).

Each keyframe's update moves the newest rotation away from what the IMU predicted from the previous estimate. In a
consistent window that correction is the gyro's noise and the vision's (hundredths of a degree); when the camera
and the IMU disagree (a time offset or extrinsic rotation the calibration does not state, a broken clock) vision
pulls the rotation by tenths of a degree every keyframe. The median correction over the last second, above
`HealthConfig.max_rotation_innovation_deg`, marks the stretch inconsistent; the report lists the stretches, and a
run still inconsistent at its end, for `consistency_verdict_s` or longer, did not recover, and neither did one
inconsistent for more than `consistency_max_share` of the time judged (an unstated offset makes the watch flicker:
minutes of disagreement cut by moments of agreement) (`vio/report/verdict.py`).
"""

from __future__ import annotations

import logging
from collections import deque

import numpy as np

from mdvio.backend.config import HealthConfig

log = logging.getLogger(__name__)


class ConsistencyWatch:
    """The rolling median of the rotation innovation, and the stretches of the run where it was too large."""

    def __init__(self, cfg: HealthConfig) -> None:
        self.cfg = cfg
        self.recent: deque[tuple[float, float]] = deque()  # (t_s, rotation innovation deg)
        self.all_deg: list[float] = []
        self.started_s: float | None = None
        self.intervals: list[list[float]] = []  # [start_s, end_s] of each inconsistent stretch; open: end = last seen
        self.inconsistent = False
        self.judged_s = 0.0  # sequence time the watch judged (from the settle time on, restarts excluded)
        self.last_judged_s: float | None = None

    def restart(self, t_s: float) -> None:
        """The estimator (re)started at `t_s`: the first seconds converge and are not judged."""
        self.started_s = t_s
        self.recent.clear()
        self.last_judged_s = None
        self._close(t_s)

    def add(self, t_s: float, rotation_innovation_deg: float) -> None:
        """One keyframe's update at sequence time `t_s` corrected the IMU's rotation by this much."""
        if self.started_s is None or t_s - self.started_s < self.cfg.consistency_settle_s:
            return
        self.all_deg.append(rotation_innovation_deg)
        if self.last_judged_s is not None:
            self.judged_s += t_s - self.last_judged_s
        self.last_judged_s = t_s
        self.recent.append((t_s, rotation_innovation_deg))
        while self.recent and self.recent[0][0] <= t_s - self.cfg.consistency_window_s:
            self.recent.popleft()
        median = float(np.median([d for _, d in self.recent]))
        if median > self.cfg.max_rotation_innovation_deg:
            if not self.inconsistent:
                log.warning(
                    "t=%.2f s: vision and IMU disagree (the update corrects the IMU's rotation by %.2f deg a keyframe):"
                    " is the camera-IMU time offset or extrinsic calibration right?",
                    t_s, median,
                )  # fmt: skip
                self.intervals.append([round(t_s, 3), round(t_s, 3)])
                self.inconsistent = True
            self.intervals[-1][1] = round(t_s, 3)
        else:
            self._close(t_s)

    def _close(self, t_s: float) -> None:
        if self.inconsistent:
            log.warning("t=%.2f s: vision and IMU agree again", t_s)
        self.inconsistent = False

    @property
    def unrecovered(self) -> bool:
        """Inconsistent at the end of what was seen, for `consistency_verdict_s` or longer."""
        return self.inconsistent and self.intervals[-1][1] - self.intervals[-1][0] >= self.cfg.consistency_verdict_s

    @property
    def inconsistent_share(self) -> float:
        """Share of the judged time spent inconsistent (0 before any)."""
        return round(min(self.inconsistent_s / self.judged_s, 1.0), 3) if self.judged_s > 0 else 0.0

    @property
    def mostly_inconsistent(self) -> bool:
        """Inconsistent for more than `consistency_max_share` of `consistency_verdict_s` or more of judged time:
        a run that flickers between agreeing and disagreeing never settled, whatever its last seconds did."""
        cfg = self.cfg
        return self.judged_s >= cfg.consistency_verdict_s and self.inconsistent_share > cfg.consistency_max_share

    @property
    def inconsistent_s(self) -> float:
        """Time spent inconsistent, s."""
        return round(sum(b - a for a, b in self.intervals), 3)

    @property
    def median_deg(self) -> float | None:
        """The run's median rotation innovation (judged keyframes only), deg; None before any."""
        return round(float(np.median(self.all_deg)), 4) if self.all_deg else None

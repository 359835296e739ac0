"""Health checks on the estimate and the log of failures and recoveries that goes into the run report."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from mdvio.backend.config import HealthConfig
from mdvio.backend.report import BackendFailure

log = logging.getLogger(__name__)


def divergence_reason(v_W: np.ndarray, bias_gyro: np.ndarray, bias_accel: np.ndarray, cfg: HealthConfig) -> str | None:
    """Why the state looks diverged (speed or bias out of physical range, NaN), or None when healthy."""
    if not (np.all(np.isfinite(v_W)) and np.all(np.isfinite(bias_gyro)) and np.all(np.isfinite(bias_accel))):
        return "non-finite state"
    if np.linalg.norm(v_W) > cfg.max_speed_mps:
        return f"speed {np.linalg.norm(v_W):.1f} m/s"
    if np.linalg.norm(bias_gyro) > cfg.max_bias_gyro:
        return f"gyro bias {np.linalg.norm(bias_gyro):.3f} rad/s"
    if np.linalg.norm(bias_accel) > cfg.max_bias_accel:
        return f"accel bias {np.linalg.norm(bias_accel):.2f} m/s^2"
    return None


@dataclass
class FailureLog:
    """Every failure the estimator detected, and what it did about it (for report.json)."""

    events: list[BackendFailure] = field(default_factory=list)

    def record(self, t_s: float, kind: str, detail: str, action: str) -> None:
        """Log one failure at sequence time `t_s` (s) and the recovery `action` taken."""
        log.warning("backend failure at t=%.3f s: %s (%s) -> %s", t_s, kind, detail, action)
        self.events.append(BackendFailure(round(t_s, 4), kind, detail[:200], action))

    @property
    def n_resets(self) -> int:
        """How many times the smoother was restarted (after a solver failure) or re-initialised (divergence)."""
        return sum(e.action in ("reset", "reinitialize") for e in self.events)

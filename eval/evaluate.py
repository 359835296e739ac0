"""Compare an estimated trajectory with ground truth: associate, align, and compute every metric."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mdvio.errors import InvalidValueError
from mdvio.eval import metrics
from mdvio.eval.align import alignment
from mdvio.eval.associate import associate
from mdvio.eval.errors import EvaluationError
from mdvio.eval.trajectory import Trajectory


@dataclass
class Comparison:
    """Associated pairs, the aligned estimate, per-pair errors and the summary (the `--json` document)."""

    gt: Trajectory
    est_aligned: Trajectory
    gt_full: Trajectory  # every ground-truth pose within the estimate's time span, for plots
    ate_m: np.ndarray
    summary: dict


def _alignment_points(gt: Trajectory, est: Trajectory, n_align: int | None) -> tuple[np.ndarray, np.ndarray]:
    if n_align is None or n_align <= 0:
        return est.p, gt.p
    return est.p[:n_align], gt.p[:n_align]


def _check_settings(n_align: int | None, max_dt: float, rpe_delta: float) -> None:
    if n_align is not None and n_align < 2:
        raise InvalidValueError(f"n_align {n_align}: align on at least 2 pairs (or leave it out for all)")
    if not (math.isfinite(max_dt) and max_dt >= 0):
        raise InvalidValueError(f"max_dt {max_dt}: a tolerance in seconds, >= 0")
    if not (math.isfinite(rpe_delta) and rpe_delta > 0):
        raise InvalidValueError(f"rpe_delta {rpe_delta}: a positive spacing (frames or m)")


def compare(
    gt: Trajectory,
    est: Trajectory,
    align: str = "se3",
    n_align: int | None = None,
    max_dt: float = 0.01,
    rpe_delta: float = 1.0,
    rpe_unit: str = "frames",
) -> Comparison:
    """Associate `est` with `gt` by time, align it (`se3`, `sim3`, `posyaw`, `none`) on the first `n_align`
    pairs (all when None) and compute ATE, RPE, path length and final drift.

    Raises:
        InvalidValueError: `n_align` below 2, `max_dt` negative or not finite, `rpe_delta` not a positive number.
    """
    _check_settings(n_align, max_dt, rpe_delta)
    for name, trajectory in (("ground truth", gt), ("estimate", est)):
        if len(trajectory.t_s) == 0:
            raise EvaluationError(f"the {name} holds no poses")
    gt_idx, est_idx = associate(gt.t_s, est.t_s, max_dt)
    if len(gt_idx) == 0:
        raise EvaluationError(
            f"no timestamps overlap within {max_dt} s: ground truth spans {gt.t_s[0]:.3f}..{gt.t_s[-1]:.3f} s, "
            f"estimate {est.t_s[0]:.3f}..{est.t_s[-1]:.3f} s"
        )
    gt_m, est_m = gt.subset(gt_idx), est.subset(est_idx)
    s, R, t = alignment(*_alignment_points(gt_m, est_m, n_align), align)
    est_a = est_m.transformed(s, R, t)
    ate = metrics.ate_translation(gt_m, est_a)
    ate_rot = metrics.ate_rotation_deg(gt_m, est_a)
    pairs = metrics.rpe_pairs(gt_m, rpe_delta, rpe_unit)
    rpe_t, rpe_r = metrics.rpe(gt_m, est_a, pairs) if len(pairs) else (np.array([]), None)
    path = gt_m.path_length()
    drift = metrics.final_drift(gt_m, est_a)
    summary = {
        "align": align,
        "n_align": int(n_align) if n_align else len(gt_idx),
        "pairs": len(gt_idx),
        "scale": s,
        "ate": metrics.error_stats(ate),
        "ate_rot_deg": None if ate_rot is None else metrics.error_stats(ate_rot),
        "rpe": {
            "delta": rpe_delta,
            "unit": rpe_unit,
            "pairs": len(pairs),
            "trans_m": metrics.error_stats(rpe_t),
            "rot_deg": None if rpe_r is None else metrics.error_stats(rpe_r),
        },
        "path_length_m": path,
        "final_drift_m": drift,
        "final_drift_percent": 100.0 * drift / path if path > 0 else None,
        "duration_s": float(gt_m.t_s[-1] - gt_m.t_s[0]),
    }
    in_span = np.flatnonzero((gt.t_s >= est.t_s[0] - max_dt) & (gt.t_s <= est.t_s[-1] + max_dt))
    return Comparison(gt_m, est_a, gt.subset(in_span), ate, summary)


def evaluate(
    gt: Trajectory,
    est: Trajectory,
    align: str = "se3",
    n_align: int | None = None,
    max_dt: float = 0.01,
    *,
    rpe_delta: float = 1.0,
    rpe_unit: str = "frames",
) -> dict:
    """The summary dict of `compare` (see there): `{"align", "pairs", "ate": {...}, "rpe": {...}, ...}`."""
    return compare(gt, est, align, n_align, max_dt, rpe_delta, rpe_unit).summary

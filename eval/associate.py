"""Timestamp association of two trajectories: nearest neighbour within a tolerance, as evo does it."""

from __future__ import annotations

import numpy as np


def match_nearest(t_query: np.ndarray, t_ref: np.ndarray, max_dt: float) -> tuple[np.ndarray, np.ndarray]:
    """For each query time, the index of the nearest sorted reference time within `max_dt`.

    Returns `(query_idx, ref_idx)` of the matched pairs. Ties go to the earlier reference time.
    """
    t_query, t_ref = np.asarray(t_query, dtype=float), np.asarray(t_ref, dtype=float)
    right = np.searchsorted(t_ref, t_query, side="right")
    upper = np.minimum(right, len(t_ref) - 1)
    lower = np.maximum(right - 1, 0)
    diff_up = np.abs(t_ref[upper] - t_query)
    diff_lo = np.abs(t_query - t_ref[lower])
    best = np.where(diff_up < diff_lo, upper, lower)
    query_idx = np.flatnonzero(np.minimum(diff_up, diff_lo) <= max_dt)
    ref_idx = best[query_idx]
    return query_idx, ref_idx


def associate(t_gt: np.ndarray, t_est: np.ndarray, max_dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs `(gt_idx, est_idx)` of poses at (nearly) the same time.

    Each pose of the sparser trajectory is paired with the nearest pose of the denser one (so ground truth
    at 200 Hz against an estimate at 10 Hz keeps every estimate), as `evo.core.sync` does.
    """
    if len(t_est) > len(t_gt):
        gt_idx, est_idx = match_nearest(t_gt, t_est, max_dt)
    else:
        est_idx, gt_idx = match_nearest(t_est, t_gt, max_dt)
    return gt_idx, est_idx

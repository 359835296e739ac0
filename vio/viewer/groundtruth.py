"""The ground truth drawn in the estimate's world frame, aligned as `vio eval` aligns (se3, time-associated)."""

from __future__ import annotations

import numpy as np

from mdvio.eval.align import alignment
from mdvio.eval.associate import associate
from mdvio.eval.trajectory import Trajectory
from mdvio.vio.viewer.events import GroundTruthView

MAX_DT_S = 0.005  # the pairing tolerance the run's own scoring uses (`vio.report.scoring`)


def aligned_groundtruth(gt: Trajectory, est: Trajectory, align: str = "se3") -> GroundTruthView | None:
    """The ground truth's positions over the estimate's time span, moved onto the estimate by the `align`
    transform fitted on the time-associated pairs; None when fewer than 3 pairs overlap (nothing to align on).

    Moving the ground truth (not the estimate) keeps every other entity of the recording where the run put it;
    for se3 the fit is the inverse of `vio eval`'s (a rigid least-squares fit is symmetric)."""
    if len(gt) == 0 or len(est) == 0:
        return None
    gt_idx, est_idx = associate(gt.t_s, est.t_s, MAX_DT_S)
    if len(gt_idx) < 3:
        return None
    s, R, t = alignment(gt.p[gt_idx], est.p[est_idx], align)
    span = (gt.t_s >= est.t_s[0] - MAX_DT_S) & (gt.t_s <= est.t_s[-1] + MAX_DT_S)
    p_W = s * gt.p[span] @ R.T + t
    return GroundTruthView(np.rint(gt.t_s[span] * 1e9).astype(np.int64), p_W, align)

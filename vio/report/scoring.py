"""Scoring a finished run against the sequence's own ground truth, and its top-view plot."""

from __future__ import annotations

from pathlib import Path

from mdvio.datasets.euroc.groundtruth import GroundTruth
from mdvio.eval.errors import MdvioError
from mdvio.eval.evaluate import compare
from mdvio.eval.trajectory import Trajectory
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.report.run_report import AlignedScore, Score, ScoreError


def score_run(
    trajectory_path: Path, groundtruth: GroundTruth | None, plot_path: Path | None = None
) -> Score | ScoreError | None:
    """ATE (se3 and posyaw) of the written trajectory against `groundtruth`; None without ground truth.

    With `plot_path`, also writes the top view (ground truth and the posyaw-aligned estimate). A run too short
    to align gives a `ScoreError` instead of failing the run.
    """
    if groundtruth is None:
        return None
    gt = Trajectory.from_T(groundtruth.t_ns * 1e-9, groundtruth.T_W_B)
    try:
        est = read_trajectory(trajectory_path, "tum")
        scores = {}
        for align in ("se3", "posyaw"):
            cmp = compare(gt, est, align, max_dt=0.005)
            s = cmp.summary
            scores[align] = AlignedScore(
                ate_rmse_m=s["ate"]["rmse"],
                ate_max_m=s["ate"]["max"],
                pairs=s["pairs"],
                final_drift_m=s["final_drift_m"],
                path_length_m=s["path_length_m"],
            )
        if plot_path is not None:
            from mdvio.eval.plots import plot_top_view

            plot_top_view(cmp, plot_path, title=f"posyaw-aligned ATE RMSE {scores['posyaw'].ate_rmse_m:.3f} m")
        return Score(se3=scores["se3"], posyaw=scores["posyaw"])
    except MdvioError as err:
        return ScoreError(str(err))

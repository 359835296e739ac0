"""One `vio run` of one input into a folder: a recording (EuRoC/ASL folder or ROS bag: run, then scored against its
own ground truth) or a feature-track replay CSV (backend only). `vio run` and `vio batch` both run inputs here."""

from __future__ import annotations

from pathlib import Path

from mdvio.datasets.euroc.groundtruth import GroundTruth
from mdvio.datasets.sequence import Sequence
from mdvio.vio.config import PipelineConfig
from mdvio.vio.report.run_report import RunReport
from mdvio.vio.viewer.run_view import RunView


def run_input(
    sequence: Path,
    out: Path,
    config: PipelineConfig,
    plot: bool = False,
    seq: Sequence | None = None,
    view: RunView | None = None,
) -> RunReport:
    """Run `sequence` into the folder `out` and return its report (also `out/report.json`). `seq`: the recording
    already opened (and its streams checked) by the caller; else a folder or a bag (its default topics) is opened
    here. `view`: shown the run as it happens, and the aligned ground truth at the end (a recording only)."""
    from mdvio.datasets.rosbag.recording import is_bag

    if seq is None and (sequence.is_dir() or is_bag(sequence)):
        from mdvio.datasets.open_sequence import BagTopics, open_sequence

        seq = open_sequence(sequence, BagTopics(stereo=config.run.stereo))
    if seq is not None:
        return _run_recording(sequence, seq, out, config, plot, view)
    from mdvio.vio.pipeline.track_replay import run_track_file  # heavy imports (gtsam) only when running

    return run_track_file(sequence, out, config.backend, progress=config.run.progress)


def _run_recording(
    sequence: Path, seq: Sequence, out: Path, config: PipelineConfig, plot: bool, view: RunView | None
) -> RunReport:
    from mdvio.json_record import to_json
    from mdvio.vio.pipeline.frame_loop import run_sequence
    from mdvio.vio.report.output import write_json_atomic
    from mdvio.vio.report.scoring import score_run

    report = run_sequence(sequence, out, config, seq, view=view)
    truth = seq.groundtruth
    if view is not None and truth is not None:
        _show_groundtruth(view, truth, out / "trajectory.txt")
    report.eval = score_run(out / "trajectory.txt", truth, out / "trajectory.png" if plot else None)
    report.eval_smoothed = score_run(out / "trajectory_smoothed.txt", truth)
    if plot and truth is None:
        from mdvio.eval.plots import plot_trajectory
        from mdvio.eval.trajectory_io import read_trajectory

        plot_trajectory(read_trajectory(out / "trajectory.txt", "tum"), out / "trajectory.png")
    write_json_atomic(out / "report.json", to_json(report))
    return report


def _show_groundtruth(view: RunView, truth: GroundTruth, trajectory: Path) -> None:
    """The ground truth, aligned onto the run's causal trajectory, for the view."""
    from mdvio.eval.trajectory import Trajectory
    from mdvio.eval.trajectory_io import read_trajectory
    from mdvio.vio.viewer.groundtruth import aligned_groundtruth

    if not trajectory.is_file() or trajectory.stat().st_size == 0:
        return
    shown = aligned_groundtruth(Trajectory.from_T(truth.t_ns * 1e-9, truth.T_W_B), read_trajectory(trajectory, "tum"))
    if shown is not None:
        view.put(shown)

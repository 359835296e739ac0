"""`report.json`, defined once: what one `vio run` writes, and what `vio batch`, `vio ablate` and scripts read
back. The JSON Schema in `docs/report.schema.json` is generated from these records
(`python -m mdvio.vio.report.run_report > docs/report.schema.json`; a test keeps the two equal).

Fields that only a recording run has (the frontend's sections) or only a feature-track replay has (its IMU noise
and focal length) are left out of the other's file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from mdvio.backend.report import BackendReport, BackendUnavailable, CalibrationReport
from mdvio.json_record import doc, from_json, json_schema, omitted


@dataclass
class StageTime:
    """Wall-clock time of one pipeline stage over the run's frames."""

    median_ms: float
    p95_ms: float
    mean_ms: float
    total_s: float
    count: int


@dataclass
class FrontendReport:
    """What the frontend did to the run's corners: detection, the motion filter, tracking, verification."""

    frames: int
    classified_frames: int = field(metadata=doc("frames MD-Net (or the oracle) classified"))
    corners_detected: int
    corners_kept: int = field(metadata=doc("new corners the motion filter kept"))
    filter_checked: int
    filter_dropped: dict[str, int] = field(metadata=doc("corners dropped by the motion filter, per class"))
    klt_lost: int
    ransac_outliers: int
    desc_rejected: int = field(metadata=doc("tracks the descriptor check cut"))
    ransac_inlier_ratio_mean: float | None
    tracks_per_frame_mean: float
    stereo_matched_per_frame_mean: float
    filter_dropped_share: float = field(metadata=doc("share of checked corners the filter dropped"))
    track_length_frames: dict[str, float] = field(metadata=doc("tracks seen and their length in frames"))
    tracks_used_per_frame_mean: float = field(metadata=doc("tracks the estimator used, per frame"))
    kept_true_class: dict[str, float] | None = field(
        default=None,
        metadata=omitted(
            "classes (by the sequence's label images) of the kept corners; with motion truth, of the used ones"
        ),
    )


@dataclass
class FramesSkipped:
    """Frames that reached the estimator as nothing, by cause."""

    undecodable_image: int
    wrong_size_image: int
    in_imu_gap: int


@dataclass
class ImuSplit:
    """A hole in the IMU stream where the run was split."""

    t_s: float
    detail: str


@dataclass
class Health:
    """What a script reads to tell a clean run from one that went on through trouble."""

    input_warnings: dict[str, int] = field(metadata=doc("input repairs by kind"))
    streams: dict[str, Any] | None = field(metadata=doc("the checked streams: rates, overlap, IMU gaps"))
    frames_skipped: FramesSkipped
    resets: int
    imu_splits: list[ImuSplit]
    divergences: int


@dataclass
class AlignedScore:
    """The trajectory against ground truth after one alignment."""

    ate_rmse_m: float
    ate_max_m: float
    pairs: int = field(metadata=doc("estimate / ground-truth pairs matched in time"))
    final_drift_m: float
    path_length_m: float


@dataclass
class Score:
    """The trajectory scored against the sequence's ground truth: after SE(3) and position+yaw alignment."""

    se3: AlignedScore
    posyaw: AlignedScore


@dataclass
class ScoreError:
    """A run that could not be scored (e.g. too short to align); the run itself stands."""

    error: str


@dataclass
class RunReport:
    """One `vio run`: its input, how it ended, the poses written, and (for recordings) the frontend's and the
    estimator's figures and the score against ground truth."""

    sequence: str = field(metadata=doc("the input: an EuRoC/ASL folder, a ROS bag or a feature-track file"))
    frames: int = field(metadata=doc("camera frames in the input"))
    sequence_duration_s: float | None = field(default=None, metadata=omitted("first to last frame, s"))
    classifier: str | None = field(default=None, metadata=omitted("mdnet | oracle | motion-oracle | none"))
    motion_filter: bool | None = field(default=None, metadata=omitted("whether corners not judged static were dropped"))
    descriptor: str | None = field(default=None, metadata=omitted("descriptor verifying tracks"))
    stereo: bool | None = field(default=None, metadata=omitted("whether cam1 was tracked too"))
    reader_warnings: dict[str, int] | None = field(default=None, metadata=omitted("what the reader repaired, by kind"))
    timeshift_cam_imu_s: float | None = field(
        default=None, metadata=omitted("t_imu = t_cam + shift; trajectories are on the IMU clock")
    )
    inputs: dict[str, str] | None = field(
        default=None, metadata=omitted("where each stream came from (bags: topics, calibration)")
    )
    imu_noise: dict[str, float] | None = field(default=None, metadata=omitted("the IMU noise a replay assumed"))
    focal_px: float | None = field(default=None, metadata=omitted("the replay's focal length, px"))
    status: str = field(
        default="running", metadata=doc("running | ok | failed | diverged | interrupted | crashed: ...")
    )
    failure_reason: str | None = field(default=None, metadata=omitted("why the run failed or diverged"))
    poses_written: int = 0
    smoothed_poses_written: int = 0
    wall_s: float = 0.0
    frames_processed: int | None = field(default=None, metadata=omitted())
    undecodable_images: int | None = field(default=None, metadata=omitted())
    wrong_size_images: int | None = field(default=None, metadata=omitted())
    realtime_factor: float | None = field(default=None, metadata=omitted("sequence duration / wall time"))
    stages_ms: dict[str, StageTime] | None = field(default=None, metadata=omitted("per-stage wall-clock time"))
    cpu_s: dict[str, float] | None = field(
        default=None,
        metadata=omitted("CPU time per process, s: pipeline (frontend, MD-Net, decoding), backend (its own process)"),
    )
    frontend: FrontendReport | None = field(default=None, metadata=omitted())
    backend: BackendReport | BackendUnavailable | None = field(default=None, metadata=omitted())
    health: Health | None = field(default=None, metadata=omitted())
    calibration: CalibrationReport | None = field(
        default=None, metadata=omitted("the online camera-IMU calibration (backend.calibration on)")
    )
    config: dict[str, Any] | None = field(default=None, metadata=omitted("a replay's backend configuration"))
    eval: Score | ScoreError | None = field(
        default=None, metadata=doc("trajectory.txt against the ground truth; null: unscored")
    )
    eval_smoothed: Score | ScoreError | None = field(default=None, metadata=doc("trajectory_smoothed.txt against it"))

    @property
    def backend_report(self) -> BackendReport | None:
        """The estimator's report, or None when the backend gave none."""
        return self.backend if isinstance(self.backend, BackendReport) else None

    def score(self, smoothed: bool = False) -> Score | None:
        """The trajectory's score (or the smoothed one's), None when unscored or unscorable."""
        value = self.eval_smoothed if smoothed else self.eval
        return value if isinstance(value, Score) else None


def read_report(text: str) -> RunReport:
    """The report that the text of a `report.json` holds.

    Raises:
        ValueError: when it is not JSON or not a report.
    """
    return from_json(RunReport, json.loads(text))


def report_schema() -> dict:
    """The JSON Schema of `report.json`."""
    return json_schema(RunReport, "mdvio report.json")


if __name__ == "__main__":
    print(json.dumps(report_schema(), indent=2))

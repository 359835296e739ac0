"""The estimator's section of `report.json` (`VioEstimator.report()`): keyframes, window, per-keyframe timing,
how it started, and every failure with what was done about it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from mdvio.json_record import doc, omitted


@dataclass
class BackendFailure:
    """One failure the estimator detected and the recovery it took."""

    t_s: float = field(metadata=doc("sequence time, s"))
    kind: str = field(metadata=doc("solver | divergence | imu_gap | ..."))
    detail: str = field(metadata=doc("what was seen (at most 200 characters)"))
    action: str = field(metadata=doc("reset | reinitialize | restart initialization | ..."))


@dataclass
class BackendReport:
    """The sliding-window estimator's run: keyframes, window, timing, start, failures."""

    keyframes: int
    window_keyframes_median: float
    smart_factors_median: float
    backend_ms_median: float
    backend_ms_p95: float
    lag_s: float
    init_mode: str | None = field(metadata=doc("static | moving; null: never initialised"))
    init_t_s: float | None = field(metadata=doc("sequence time of the first start, s"))
    init_attempts_moving: int = field(metadata=doc("moving-start attempts"))
    zero_velocity_keyframes: int = field(metadata=doc("keyframes given a zero-velocity prior"))
    outlier_observations: int = field(metadata=doc("landmark observations the reprojection gate refused"))
    smoothed_keyframes: int = field(metadata=doc("keyframes released with their smoothed pose"))
    failures: list[BackendFailure] = field(metadata=doc("every failure, in order"))
    resets: int = field(metadata=doc("restarts and re-initialisations"))
    frames_in_imu_gap: int = field(metadata=doc("frames inside an IMU gap (no pose)"))
    initialized_at_end: bool = field(metadata=doc("whether the estimator was running at the end"))
    rotation_innovation_deg_median: float | None = field(
        metadata=doc("median rotation an update adds to the IMU's prediction (consistent: hundredths of a degree)")
    )
    inconsistent: list[list[float]] = field(
        metadata=doc("[start_s, end_s] of each stretch where vision and the IMU disagreed (its poses are suspect)")
    )
    inconsistent_s: float = field(metadata=doc("time spent inconsistent, s"))
    inconsistent_at_end: bool = field(
        metadata=doc("still inconsistent at the end, for health.consistency_verdict_s or longer: it did not recover")
    )
    motion_belief: dict[str, Any] | None = field(
        default=None, metadata=omitted("the motion belief's counts (when it is on)")
    )
    # defaults: reports written before these fields existed still read (vio batch resumes from them)
    inconsistent_share: float = field(default=0.0, metadata=doc("the inconsistent share of the time the watch judged"))
    mostly_inconsistent: bool = field(
        default=False, metadata=doc("inconsistent for more than health.consistency_max_share of it: it never settled")
    )
    no_parallax_s: float = field(
        default=0.0, metadata=doc("time the window had no parallax while moving (a camera turning in place), s")
    )
    frames_without_vision: int = field(
        default=0, metadata=doc("frames after the start with under 5 tracks (covered, dark, blurred): the IMU alone")
    )
    process_cpu_s: float | None = field(
        default=None, metadata=doc("CPU time of the backend's own process, s; null: it ran in the pipeline's process")
    )
    init_scale_rel_sigma: float | None = field(
        default=None,
        metadata=doc("a moving start's scale uncertainty, a share of the scale (above 0.08: its first poses suspect)"),
    )


@dataclass
class BackendUnavailable:
    """The backend gave no report: its process is gone or frames were still pending."""

    unavailable: str


@dataclass
class CalibrationSample:
    """The online calibration's estimate after one solve."""

    t_s: float = field(metadata=doc("camera time of the solve, s"))
    time_offset_s: float = field(metadata=doc("t_imu = t_cam + offset"))
    time_offset_sigma_s: float = field(metadata=doc("its posterior sigma (the prior's where the motion says nothing)"))
    rotation_correction_deg: list[float] = field(
        metadata=doc("extrinsic rotation correction, rotation vector in the camera frame, deg (zeros: not estimated)")
    )


@dataclass
class CalibrationReport:
    """The online camera-IMU calibration (`backend/online_calibration.py`): the final estimate, its sigmas, the
    estimate over time, and what contradicts the calibration file (a calibration that is wrong)."""

    time_offset_estimated: bool = field(metadata=doc("whether the offset was estimated"))
    extrinsic_rotation_estimated: bool = field(metadata=doc("whether the extrinsic rotation was estimated"))
    prior_time_offset_s: float = field(metadata=doc("the calibration's offset (the prior's mean)"))
    time_offset_s: float = field(metadata=doc("the final estimate"))
    time_offset_sigma_s: float = field(metadata=doc("its sigma"))
    rotation_correction_deg: list[float] = field(metadata=doc("final extrinsic rotation correction, deg"))
    rotation_sigma_deg: list[float] = field(metadata=doc("its sigma per axis, deg"))
    T_B_C: list[list[float]] = field(metadata=doc("the camera in the body frame with the correction applied"))
    rotation_pairs: int = field(metadata=doc("vision-gyro rotation pairs in the last solve"))
    beyond_prior: list[str] = field(
        metadata=doc(
            "estimates that contradict the calibration (beyond 3 sigma and backend.calibration.wrong_*): it was wrong"
        )
    )
    history: list[CalibrationSample] = field(metadata=doc("the estimate after each solve"))
    excited_share: float = field(
        default=0.0, metadata=doc("of the last solve's pairs, those whose angular velocity changed enough to tell")
    )

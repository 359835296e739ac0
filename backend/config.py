"""Every tunable of the backend, with its unit and what it does, in one section per concern.

Calibration is not in here: the camera's focal length (which converts the pixel tunables to normalised units)
comes from the sequence's calibration, as the estimator's `focal_px` argument.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mdvio.errors import InvalidValueError
from mdvio.tunables import Tunables, section, tunable


@dataclass
class WindowConfig(Tunables):
    """The sliding window and when a frame becomes a keyframe."""

    lag_s: float = tunable(2.5, "fixed-lag smoother window", unit="s", gt=0)
    relinearize_threshold: float = tunable(
        0.01, "iSAM2 relinearizes a variable whose update exceeds this", unit="tangent units", gt=0
    )
    keyframe_interval_s: float = tunable(0.1, "a keyframe at least this often", unit="s", gt=0)
    keyframe_min_interval_s: float = tunable(0.05, "never two keyframes closer than this", unit="s")
    keyframe_min_tracked_ratio: float = tunable(
        0.5, "keyframe early when fewer than this share of the last keyframe's tracks survive", le=1
    )


@dataclass
class VisionConfig(Tunables):
    """Observations, smart factors and the landmarks they become."""

    pixel_sigma_px: float = tunable(2.0, "reprojection noise of one observation", unit="px", gt=0)
    # GTSAM's default tolerance (1.0) assumes pixel coordinates; the factors work in normalised ones
    rank_tolerance_px: float = tunable(0.5, "triangulation rank tolerance", unit="px", gt=0)
    outlier_threshold_px: float = tunable(
        3.0, "an observation is dropped when its reprojection error exceeds this", unit="px", gt=0
    )
    min_track_keyframes: int = tunable(3, "a track becomes a factor once seen in this many keyframes", ge=2)
    min_parallax_px: float = tunable(3.0, "... and once its observations spread over this many px", unit="px")
    # a camera that only turns (in place, hovering, at a light) triangulates nothing: without these, its window
    # holds no visual factor and its rotation is the gyro's, drift and all (`bench/bench_hard_motion.py`)
    rotation_only_tracks: bool = tunable(
        True, "in a window without parallax, tracks short of min_parallax_px constrain rotation as points at infinity"
    )
    no_parallax_share: float = tunable(
        0.8, "the window has no parallax when this share of its tracks fit a point at infinity", gt=0, le=1
    )
    no_parallax_min_turn_deg: float = tunable(
        2.0, "... and only while the camera turns this much over the window (a still one needs none)", unit="deg"
    )
    # a cap for speed: rotation is well determined by a few dozen bearings
    max_infinity_tracks: int = tunable(
        60, "... and at most this many of them (with those living on as landmarks), the longest-lived first", ge=1
    )
    landmark_max_distance_m: float = tunable(
        40.0, "triangulated points farther than this are degenerate", unit="m", gt=0
    )
    keep_leaving_tracks: bool = tunable(
        True, "a factor losing a keyframe to the window edge lives on as a landmark (if the two bounds below allow)"
    )
    # a low-parallax track's depth is too poorly known to start a landmark from
    keep_min_parallax_px: float = tunable(40.0, "... if its rays spread over this many px", unit="px")
    # an unsettled landmark drags the window's poses (`bench/bench_pipeline_seeds.py`, `bench/bench_backend.py`)
    keep_max_chi2_per_obs: float = tunable(
        0.3,
        "... and if settled: whitened squared error per observation below this, at the current poses; .inf: no test",
        gt=0,
        inf_ok=True,
    )
    max_track_keyframes: int = tunable(
        25, "longest observation list one smart factor keeps (oldest dropped first)", ge=2
    )
    # a cap for speed, not accuracy (`bench/bench_pipeline_seeds.py --config` compares caps)
    max_tracks_per_keyframe: int = tunable(
        0, "a keyframe's observations the backend takes, oldest tracks first; 0 = all"
    )


@dataclass
class ImuConfig(Tunables):
    """The IMU noise model the preintegration uses."""

    # motor vibration and unmodelled effects; tuned on the real eqvio file (`bench/bench_backend.py --quick`)
    imu_noise_scale: float = tunable(5.0, "factor on the datasheet noise densities", gt=0)
    # the gyro's white noise on top: 0.2 gives its datasheet density, which a datasheet gyro meets over a keyframe
    # interval (vision measures that rotation less precisely): better on simulated and real turning footage and on
    # stopping, worse on hover ATE and hand-held (`bench/bench_hard_motion.py`, docs/results.md "The gyro's own noise")
    gyro_noise_scale: float = tunable(1.0, "factor on imu_noise_scale for the gyro's white-noise density", gt=0)
    # it decorrelates p from v in the preintegrated covariance; much smaller, a datasheet-tight IMU's covariance
    # is too near singular for Cholesky (resets in `bench/bench_backend_seeds.py`)
    integration_sigma: float = tunable(1e-3, "preintegration position noise density", unit="m/sqrt(s)", gt=0)


@dataclass
class PriorConfig(Tunables):
    """Priors on a start's first keyframe and on the oldest keyframe of the window."""

    prior_yaw_sigma_rad: float = tunable(1e-3, "first pose's yaw (gauge)", unit="rad", gt=0)
    prior_tilt_sigma_rad: float = tunable(
        1e-3, "first pose's roll/pitch after a static start (gravity from the accel)", unit="rad", gt=0
    )
    # its gravity is off by degrees; a tight prior would keep that tilt and bias the accel instead
    # (`bench/bench_backend_seeds.py --starts moving`)
    init_tilt_sigma_rad: float = tunable(0.05, "... after a visual-inertial alignment", unit="rad", gt=0)
    prior_pose_pos_sigma_m: float = tunable(1e-3, "first pose's position (gauge)", unit="m", gt=0)
    prior_velocity_sigma_mps: float = tunable(
        0.05, "first velocity after a static start (moving starts: init_velocity_sigma_mps)", unit="m/s", gt=0
    )
    init_velocity_sigma_mps: float = tunable(0.3, "velocity prior after a visual-inertial alignment", unit="m/s", gt=0)
    prior_bias_gyro_sigma: float = tunable(5e-3, "first gyro bias", unit="rad/s", gt=0)
    prior_bias_accel_sigma: float = tunable(0.1, "first accelerometer bias", unit="m/s^2", gt=0)
    oldest_pose_rot_sigma_rad: float = tunable(
        0.05, "weak prior on the oldest pose kept (conditioning): rotation", unit="rad", gt=0
    )
    oldest_pose_pos_sigma_m: float = tunable(0.1, "... and position", unit="m", gt=0)
    # a still body's window otherwise slides against the poses it gave out, most as the body moves off
    # (docs/results.md, "Hard motion"; `python bench/bench_hard_motion.py --cases stops hover`)
    oldest_still_pos_sigma_m: float = tunable(
        0.005,
        "... and position, while that keyframe stands still after the body moved (a stop); 0: as when moving",
        unit="m",
        ge=0,
    )


@dataclass
class StillnessConfig(Tunables):
    """When the body counts as still: zero-velocity priors, and a static start."""

    zero_velocity_flow_px: float = tunable(
        0.3, "median flow over the baseline below this -> zero-velocity prior", unit="px"
    )
    zero_velocity_baseline_s: float = tunable(
        0.5, "compare with the keyframe this long ago (motion grows with it, noise does not)", unit="s", gt=0
    )
    zero_velocity_sigma_mps: float = tunable(0.01, "zero-velocity prior", unit="m/s", gt=0)
    # off: the real EuRoC excerpt's standing MAV wobbles (motors on), and a zero-rotation factor there costs ATE;
    # on simulated stillness it teaches the gyro its bias (docs/results.md, "Hard motion")
    zero_rotation_sigma_rad: float = tunable(
        0.0, "rotation between consecutive still keyframes (zero angular-rate update); 0: none", unit="rad", ge=0
    )
    # slow motion the flow misses shows in the IMU; 10 x (5 x datasheet) lets running motors' vibration
    # (eqvio, EuRoC V1_01) count as still
    zero_velocity_imu_sigmas: float = tunable(
        10.0,
        "still only if every gyro/accel axis' std over the baseline is below this many modelled (scaled) "
        "white-noise sigmas per sample",
        gt=0,
    )
    track_jitter_px: float = tunable(
        0.0,
        "known frame-to-frame noise of a track position per axis (simulated tracks); raises the still-flow "
        "threshold by the median flow this noise alone gives",
        unit="px",
    )
    static_window_s: float = tunable(0.5, "IMU window a static start averages", unit="s", gt=0)
    static_gyro_std_max: float = tunable(
        0.1, "gyro std in that window below this (and tiny flow) -> static start", unit="rad/s", gt=0
    )
    static_accel_std_max: float = tunable(0.6, "accel-norm std below this (motors vibrate)", unit="m/s^2", gt=0)

    @property
    def still_flow_px(self) -> float:
        """Median flow (px) below which the image is still: the motion margin plus what track jitter alone gives.

        The difference of two observations with per-axis noise `s` has a Rayleigh norm of median `1.18 sqrt(2) s`.
        """
        return self.zero_velocity_flow_px + np.sqrt(2.0 * np.log(2.0)) * np.sqrt(2.0) * self.track_jitter_px


@dataclass
class MovingStartConfig(Tunables):
    """The visual-inertial alignment that starts the estimator while the body moves."""

    init_window_s: float = tunable(1.5, "frames the visual-inertial alignment uses", unit="s", gt=0)
    init_refine_iterations: int = tunable(5, "smoother iterations over the aligned frames' tracks before they go out")
    init_min_parallax_px: float = tunable(
        10.0, "parallax between the first alignment frame and its two-view partner", unit="px", gt=0
    )
    # a gyro bias up to 0.1 rad/s over 1.5 s gives 9 deg, plus bas-relief; an essential matrix that decomposed
    # into nonsense is off by far more
    init_max_rotation_gap_deg: float = tunable(
        20.0, "the two-view rotation may differ this much from the gyro's at zero bias", unit="deg", gt=0
    )
    init_bias_gyro_sigma: float = tunable(0.1, "gyro bias prior of the start's bundle adjustment", unit="rad/s", gt=0)
    # a start on an uncertain bias diverges (`pytest tests/backend/test_eqvio.py -k in_flight` cuts the eqvio file)
    init_max_bias_gyro_sigma: float = tunable(
        0.004, "a start whose window leaves the gyro bias less certain than this waits", unit="rad/s", gt=0
    )
    # off: at 0.08 it kept a street's start from straying 1.8 m, but it also waited out an unstated camera-IMU time
    # offset (whose alignments are all inconsistent) until too late for the consistency watch to say so, and
    # passed over a good start with the filter off (docs/results.md, "Moving starts")
    init_max_scale_rel_sigma: float = tunable(
        float("inf"),
        "... and one whose alignment leaves the scale less certain than this share of it (0.08 in docs/results.md); "
        ".inf: no test",
        gt=0, inf_ok=True,
    )  # fmt: skip


@dataclass
class HealthConfig(Tunables):
    """What counts as divergence, and the priors a reset restarts the smoother with."""

    max_bias_gyro: float = tunable(0.3, "|b_g| above this means divergence", unit="rad/s", gt=0)
    max_bias_accel: float = tunable(1.5, "|b_a| above this means divergence", unit="m/s^2", gt=0)
    max_speed_mps: float = tunable(30.0, "|v| above this means divergence", unit="m/s", gt=0)
    reset_pose_sigma_rad: float = tunable(0.01, "prior on the pose a reset restarts from: rotation", unit="rad", gt=0)
    reset_pose_sigma_m: float = tunable(0.01, "... and position", unit="m", gt=0)
    reset_velocity_sigma_mps: float = tunable(0.2, "... and velocity", unit="m/s", gt=0)
    # between what consistent windows correct and what an unstated camera-IMU offset makes them correct, with a
    # margin both ways (bench/bench_consistency.py; docs/results.md)
    max_rotation_innovation_deg: float = tunable(
        0.2, "vision and IMU disagree when the median rotation the update adds to the IMU's prediction exceeds this",
        unit="deg", gt=0,
    )  # fmt: skip
    consistency_window_s: float = tunable(1.0, "... over this much of the run", unit="s", gt=0)
    consistency_settle_s: float = tunable(2.0, "... not judged this soon after a (re)start", unit="s", ge=0)
    # consistent streets have had short stretches (crowds); a wrong calibration lasts the whole run
    consistency_verdict_s: float = tunable(
        3.0, "a stretch still open at the end and this long means the run never recovered (it ends diverged)",
        unit="s", gt=0,
    )  # fmt: skip
    # consistent streets, crowds and all, have spent at most a few percent of a run inconsistent; unstated
    # offsets of 15-30 ms, 60-90 % (docs/results.md, "A run that goes wrong says so")
    consistency_max_share: float = tunable(
        0.3, "... and so does a run inconsistent for more than this share of the time judged", gt=0, le=1
    )


@dataclass
class MotionConfig(Tunables):
    """The per-track motion belief (`backend/motion_belief.py`), used when the frontend's `motion_evidence` is on:
    MD-Net's P(moving) is the prior, each keyframe's multi-view reprojection test of the track the evidence."""

    admit_at: float = tunable(0.75, "a track enters the smoother once its belief of being static reaches this", le=1)
    # below admit_at: a track near the bound does not flicker in and out (each entry rebuilds its factor)
    evict_below: float = tunable(
        0.4, "... and leaves it when the belief falls below this (with its factor, when its geometry moves)", le=1
    )
    prior_without_classifier: float = tunable(
        0.9, "belief of being static a track starts from when no classifier ran (geometry alone)", gt=0, le=1
    )
    prior_clip: float = tunable(0.01, "class probabilities are clipped to [clip, 1 - clip]: no prior is certain", gt=0)
    # the test's observations are keyframe observations at the smoother's poses: KLT noise and drift plus pose
    # error, as the smart factors' `vision.pixel_sigma_px` (tighter, and long static tracks get evicted)
    sigma_px: float = tunable(
        2.0, "reprojection noise of a static track's observation in the motion test", unit="px", gt=0
    )
    moving_scale: float = tunable(
        4.0, "a moving track's residuals are modelled as this many times larger (Gaussian scale mixture)", gt=1
    )
    min_keyframes: int = tunable(3, "a track is tested once seen in this many keyframes of the window", ge=3)
    max_keyframes: int = tunable(12, "the test uses the track's newest this many keyframes", ge=3)
    # consecutive tests share most observations: each counts for less than an independent one
    evidence_weight: float = tunable(0.5, "weight of one keyframe's test in the belief", gt=0, le=1)
    evidence_clip: float = tunable(3.0, "one test moves the log-odds towards moving by at most this", gt=0)
    # trust is earned slowly: a mover going the camera's way fits a static point too, and admitting one costs more
    # than keeping a parked car out a little longer
    trust_clip: float = tunable(1.0, "... and towards static by at most this", gt=0)
    # with little parallax any track fits a static point at some depth (the mover the camera follows fits one
    # farther away): such a fit says nothing for the track, only a misfit says something against it
    trust_min_parallax_px: float = tunable(
        25.0, "a test counts towards static only if the track's rays spread over this many px", unit="px"
    )
    trust_still_baseline_m: float = tunable(
        0.05,
        "... or if the camera moved less than this over the track's test (standing, turning; 0: off)",
        unit="m",
        ge=0,
    )
    evidence_decay: float = tunable(
        0.9, "per keyframe, old evidence keeps this share: a parked car that drives off is evicted", gt=0, le=1
    )
    outlier_penalty: float = tunable(
        1.0, "log-odds against static for each observation the smoother's gate rejected", unit="log-odds"
    )


@dataclass
class CalibrationConfig(Tunables):
    """Online camera-IMU calibration (`backend/online_calibration.py`): vision's rotation between frames a short
    span apart against the gyro's, for the time offset and the extrinsic rotation."""

    time_offset: bool = tunable(False, "estimate the camera-IMU time offset while running")
    extrinsic_rotation: bool = tunable(False, "estimate the camera-IMU rotation while running (mono only)")
    time_offset_sigma_s: float = tunable(0.02, "prior sigma of the offset around the calibration's", unit="s", gt=0)
    extrinsic_rotation_sigma_deg: float = tunable(
        3.0, "prior sigma of the extrinsic rotation around the calibration's, per axis", unit="deg", gt=0
    )
    bias_sigma: float = tunable(0.1, "prior sigma of the gyro bias (estimated with them)", unit="rad/s", gt=0)
    point_sigma_px: float = tunable(0.7, "noise of one tracked point in the two-view rotation", unit="px", gt=0)
    # long enough for the angular velocity to change (that is what the offset shows in), short enough for most
    # tracks to live through it
    pair_span_s: float = tunable(0.2, "vision's rotations are between frames this far apart", unit="s", gt=0)
    # the offset shows in the motion's angular acceleration; the samples' white noise must not (a handheld
    # camera's motion is below 5 Hz, where a 50 ms average changes it by under 1 %)
    gyro_smoothing_s: float = tunable(0.05, "gyro samples are averaged over this before the comparison", unit="s")
    excitation_sigmas: float = tunable(
        5.0, "a pair informs the offset when its angular velocity changes by this many gyro noise sigmas", gt=0
    )
    pair_every_frames: int = tunable(2, "a rotation pair every this many frames", ge=1)
    min_points: int = tunable(20, "a pair needs this many common tracks", ge=8)
    max_points: int = tunable(200, "... and uses at most this many (the cost of a pair)", ge=8)
    window_s: float = tunable(20.0, "the solve uses the pairs of the last this many seconds", unit="s", gt=0)
    solve_every_s: float = tunable(1.0, "solve (and hand the estimate to the smoother) this often", unit="s", gt=0)
    min_pairs: int = tunable(10, "no solve before this many pairs", ge=1)
    hold_s: float = tunable(
        3.0, "the smoother waits at most this long for the first estimates (it starts from them)", unit="s"
    )
    wrong_offset_s: float = tunable(
        0.002, "the run says the file's offset is wrong when the estimate is this far off (and 3 sigma)", unit="s"
    )
    wrong_rotation_deg: float = tunable(
        0.5, "... and its extrinsic rotation when the correction exceeds this on an axis (and 3 sigma)", unit="deg"
    )
    stale_offset_s: float = tunable(
        0.002, "pairs tracked while the applied offset was this far from today's are left out", unit="s", gt=0
    )
    # a weakly excited estimate wanders within its prior (the real EuRoC excerpt's standing MAV: -5 +- 3 ms)
    apply_time_offset_sigma_s: float = tunable(
        0.002, "the smoother gets the offset estimate once its sigma is below this", unit="s", gt=0
    )
    apply_rotation_sigma_deg: float = tunable(
        0.5, "... and the extrinsic rotation once its sigma is below this on every axis", unit="deg", gt=0
    )


@dataclass
class BackendConfig(Tunables):
    """Tunables of the sliding-window VIO. Defaults fit EuRoC-like data (20 Hz camera, 200 Hz IMU)."""

    window: WindowConfig = section(WindowConfig, "sliding window and keyframes")
    vision: VisionConfig = section(VisionConfig, "observations, smart factors, landmarks")
    imu: ImuConfig = section(ImuConfig, "IMU noise model")
    priors: PriorConfig = section(PriorConfig, "start and window priors")
    stillness: StillnessConfig = section(StillnessConfig, "zero-velocity priors, static start")
    moving_start: MovingStartConfig = section(MovingStartConfig, "visual-inertial alignment of a moving start")
    health: HealthConfig = section(HealthConfig, "divergence checks, reset priors")
    motion: MotionConfig = section(MotionConfig, "per-track motion belief (frontend.filter.motion_evidence on)")
    calibration: CalibrationConfig = section(CalibrationConfig, "online camera-IMU time offset and extrinsic rotation")

    def __post_init__(self) -> None:
        if self.moving_start.init_window_s >= self.window.lag_s:
            raise InvalidValueError(
                f"moving_start.init_window_s ({self.moving_start.init_window_s} s) must be shorter than "
                f"window.lag_s ({self.window.lag_s} s): a moving start's keyframes all enter the sliding window at once"
            )
        if self.motion.evict_below > self.motion.admit_at:
            raise InvalidValueError(
                f"motion.evict_below ({self.motion.evict_below}) must not exceed "
                f"motion.admit_at ({self.motion.admit_at})"
            )
        if self.motion.max_keyframes < self.motion.min_keyframes:
            raise InvalidValueError("motion.max_keyframes must be at least motion.min_keyframes")

"""Every tunable of the backend, with its unit and what it does, in one section per concern.

Calibration is not in here: the camera's focal length (which converts the pixel tunables to normalised units)
comes from the sequence's calibration, as the estimator's `focal_px` argument.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from mdvio.errors import InvalidValueError


@dataclass
class WindowConfig:
    """The sliding window and when a frame becomes a keyframe."""

    lag_s: float = 2.5  # fixed-lag smoother window, s
    relinearize_threshold: float = 0.01  # iSAM2 relinearizes a variable whose update exceeds this (tangent units)
    keyframe_interval_s: float = 0.1  # a keyframe at least this often, s
    keyframe_min_interval_s: float = 0.05  # never two keyframes closer than this, s
    keyframe_min_tracked_ratio: float = 0.5  # keyframe early when fewer of the last keyframe's tracks survive


@dataclass
class VisionConfig:
    """Observations, smart factors and the landmarks they become."""

    pixel_sigma_px: float = 2.0  # reprojection noise of one observation, px (eqvio meta: 3.7 px^2 variance)
    rank_tolerance_px: float = 0.5  # triangulation rank tolerance (GTSAM's default 1.0 assumes px units!), px
    outlier_threshold_px: float = 3.0  # observation dropped when its reprojection error exceeds this, px
    min_track_keyframes: int = 3  # a track becomes a factor once seen in this many keyframes
    min_parallax_px: float = 3.0  # ... and once its observations spread over this many px
    landmark_max_distance_m: float = 40.0  # triangulated points farther than this are degenerate, m
    keep_leaving_tracks: bool = True  # a factor losing a keyframe to the window edge lives on as a landmark
    keep_min_parallax_px: float = 40.0  # ... if its rays spread over this many px
    # (a low-parallax track's depth is too poorly known to start a landmark from)
    keep_max_chi2_per_obs: float = 0.3  # ... and if settled: whitened squared error per observation below this
    # at the current poses (~1.1 px RMS at 2 px sigma). An unsettled landmark drags the window's poses
    # (`bench/bench_pipeline_seeds.py`, `bench/bench_backend.py --quick` on the eqvio file)
    max_track_keyframes: int = 25  # longest observation list one smart factor keeps (oldest dropped first)
    max_tracks_per_keyframe: int = 0  # a keyframe's observations the backend takes, oldest tracks first; 0 = all.
    # A cap for speed, not accuracy (`bench/bench_pipeline_seeds.py --config` compares caps)


@dataclass
class ImuConfig:
    """The IMU noise model the preintegration uses."""

    imu_noise_scale: float = 5.0  # inflate the datasheet densities (motor vibration, unmodelled effects)
    # tuned on the real eqvio file (`bench/bench_backend.py --quick`)
    integration_sigma: float = 1e-3  # preintegration position noise density, m/sqrt(s)
    # It decorrelates p from v in the preintegrated covariance; much smaller, a datasheet-tight IMU's covariance
    # is too near singular for Cholesky (resets in `bench/bench_backend_seeds.py`)


@dataclass
class PriorConfig:
    """Priors on a start's first keyframe and on the oldest keyframe of the window."""

    prior_yaw_sigma_rad: float = 1e-3  # first pose's yaw (gauge), rad
    prior_tilt_sigma_rad: float = 1e-3  # first pose's roll/pitch after a static start (gravity from the accel), rad
    init_tilt_sigma_rad: float = 0.05  # ... after a visual-inertial alignment, rad
    # (its gravity is off by degrees; a tight prior would keep that tilt and bias the accel instead:
    # `bench/bench_backend_seeds.py --starts moving`)
    prior_pose_pos_sigma_m: float = 1e-3  # first pose (gauge), m
    prior_velocity_sigma_mps: float = 0.05  # first velocity, m/s (moving starts use `init_velocity_sigma_mps`)
    init_velocity_sigma_mps: float = 0.3  # velocity prior after a visual-inertial alignment, m/s
    prior_bias_gyro_sigma: float = 5e-3  # rad/s
    prior_bias_accel_sigma: float = 0.1  # m/s^2
    oldest_pose_rot_sigma_rad: float = 0.05  # weak prior on the oldest pose kept (conditioning), rad
    oldest_pose_pos_sigma_m: float = 0.1  # m


@dataclass
class StillnessConfig:
    """When the body counts as still: zero-velocity priors, and a static start."""

    zero_velocity_flow_px: float = 0.3  # median flow over the baseline below this -> zero-velocity prior, px
    zero_velocity_baseline_s: float = 0.5  # compare with the keyframe this long ago (motion grows, noise not), s
    zero_velocity_sigma_mps: float = 0.01  # m/s
    zero_velocity_imu_sigmas: float = 10.0  # still only if every gyro/accel axis' std over the baseline is below
    # this many (modelled, i.e. scaled) white-noise sigmas per sample: slow motion the flow misses shows here;
    # 10 x (5 x datasheet) lets running motors' vibration (eqvio, EuRoC V1_01) count as still
    track_jitter_px: float = 0.0  # known frame-to-frame noise of a track position per axis, px (simulated tracks);
    # the still-flow threshold is raised by the median flow this noise alone gives (1.18 * sqrt(2) * jitter)
    static_window_s: float = 0.5  # IMU window a static start averages, s
    static_gyro_std_max: float = 0.1  # gyro std in that window below this (and tiny flow) -> static, rad/s
    static_accel_std_max: float = 0.6  # accel-norm std below this (motors vibrate), m/s^2

    @property
    def still_flow_px(self) -> float:
        """Median flow (px) below which the image is still: the motion margin plus what track jitter alone gives.

        The difference of two observations with per-axis noise `s` has a Rayleigh norm of median `1.18 sqrt(2) s`.
        """
        return self.zero_velocity_flow_px + np.sqrt(2.0 * np.log(2.0)) * np.sqrt(2.0) * self.track_jitter_px


@dataclass
class MovingStartConfig:
    """The visual-inertial alignment that starts the estimator while the body moves."""

    init_window_s: float = 1.5  # frames the visual-inertial alignment uses, s
    init_refine_iterations: int = 5  # smoother iterations over the aligned frames' tracks before they go out
    init_min_parallax_px: float = 10.0  # parallax between the first alignment frame and its two-view partner, px
    init_max_rotation_gap_deg: float = 20.0  # the two-view rotation may differ this much from the gyro's at zero
    # bias, deg (bias up to 0.1 rad/s over 1.5 s: 9 deg, plus bas-relief); an essential matrix that decomposed
    # into nonsense is off by far more
    init_bias_gyro_sigma: float = 0.1  # gyro bias prior of the start's bundle adjustment, rad/s (EuRoC: 0.077)
    init_max_bias_gyro_sigma: float = 0.004  # a start whose window leaves the gyro bias less certain waits, rad/s:
    # a start on an uncertain bias diverges (`pytest tests/test_backend_eqvio.py -k in_flight` cuts the eqvio file)


@dataclass
class HealthConfig:
    """What counts as divergence, and the priors a reset restarts the smoother with."""

    max_bias_gyro: float = 0.3  # |b_g| above this means divergence, rad/s
    max_bias_accel: float = 1.5  # |b_a| above this means divergence, m/s^2
    max_speed_mps: float = 30.0  # |v| above this means divergence, m/s
    reset_pose_sigma_rad: float = 0.01  # prior on the pose a reset restarts from, rad
    reset_pose_sigma_m: float = 0.01  # m
    reset_velocity_sigma_mps: float = 0.2  # m/s


@dataclass
class BackendConfig:
    """Tunables of the sliding-window VIO. Defaults fit EuRoC-like data (20 Hz camera, 200 Hz IMU)."""

    window: WindowConfig = field(default_factory=WindowConfig)  # sliding window / keyframes
    vision: VisionConfig = field(default_factory=VisionConfig)  # observations, smart factors, landmarks
    imu: ImuConfig = field(default_factory=ImuConfig)  # IMU noise model
    priors: PriorConfig = field(default_factory=PriorConfig)  # start and window priors
    stillness: StillnessConfig = field(default_factory=StillnessConfig)  # zero-velocity priors, static start
    moving_start: MovingStartConfig = field(default_factory=MovingStartConfig)  # visual-inertial alignment
    health: HealthConfig = field(default_factory=HealthConfig)  # divergence checks, reset priors

    def __post_init__(self) -> None:
        if self.moving_start.init_window_s >= self.window.lag_s:
            raise InvalidValueError(
                f"moving_start.init_window_s ({self.moving_start.init_window_s} s) must be shorter than "
                f"window.lag_s ({self.window.lag_s} s): a moving start's keyframes all enter the sliding window at once"
            )


def replaced(config: BackendConfig, **sections: dict[str, object]) -> BackendConfig:
    """A copy of `config` with fields of the named sections changed (and validated again):
    `replaced(config, window={"lag_s": 4.0})`."""
    changes = {name: replace(getattr(config, name), **values) for name, values in sections.items()}
    return replace(config, **changes)

"""Stillness detection for the estimator: while neither the image nor the IMU moves, velocity and accelerometer
bias are barely observable, so each such keyframe gets a zero-velocity prior on `V(k)`; optionally
(`zero_rotation_sigma_rad`) also a zero-rotation factor from the keyframe before it (a zero angular-rate update):
the gyro then reads its own bias, which nothing else measures while still (a still camera's tracks triangulate
nothing). It is off by default: a standing MAV with its motors on wobbles more than it allows."""

from __future__ import annotations

import gtsam
import numpy as np
from gtsam.symbol_shorthand import V, X

from mdvio.backend.config import StillnessConfig
from mdvio.backend.initialization import imu_spread_within_noise
from mdvio.backend.keyframes import median_flow_px
from mdvio.types import FrameObservations, ImuBatch

UNCONSTRAINED_M = 100.0  # the zero-rotation factor's sigma on translation: it says nothing there


class StillnessDetector:
    """Decides per keyframe whether the body stands still and adds the zero-velocity prior if so.

    Keeps the keyframes of the last `zero_velocity_baseline_s` (flow is measured against the oldest of them, so
    a slow drift shows over the whole baseline) and the times of the priors it added, for the report and tests.
    """

    def __init__(self, cfg: StillnessConfig, focal_px: float, gyro_sigma: float, accel_sigma: float) -> None:
        """`focal_px`: the camera's focal length, px; `gyro_sigma`, `accel_sigma`: modelled white noise of one IMU
        sample (rad/s, m/s^2)."""
        self.cfg, self.focal_px = cfg, focal_px
        self.gyro_sigma, self.accel_sigma = gyro_sigma, accel_sigma
        self.recent_kf_obs: list[FrameObservations] = []  # keyframes of the last zero_velocity_baseline_s
        self.zero_velocity_times_s: list[float] = []  # sequence time of each zero-velocity prior, s
        # still keyframes after the body moved since the last start (a start's own stillness is its first pose
        # prior's): the window's oldest-pose prior holds those tighter (`PriorConfig.oldest_still_pos_sigma_m`)
        self.still_after_motion: set[int] = set()
        self.moved = False

    @property
    def n_zero_velocity(self) -> int:
        """How many zero-velocity priors were added."""
        return len(self.zero_velocity_times_s)

    def restart(self, keyframes: list[FrameObservations]) -> None:
        """The smoother (re)started at these keyframes: the baseline begins with them."""
        self.recent_kf_obs = list(keyframes)
        self.moved = False

    def add_zero_velocity(
        self,
        graph: gtsam.NonlinearFactorGraph,
        k: int,
        obs: FrameObservations,
        last_kf_obs: FrameObservations,
        imu: ImuBatch,
        t_s: float,
    ) -> bool:
        """Keyframe `k` (`obs`, at sequence time `t_s`) follows `last_kf_obs`: pin its velocity to zero if still;
        returns whether it did.

        Call once per keyframe, in order: it also moves the baseline on by `obs`."""
        cfg = self.cfg
        self.recent_kf_obs = [
            o for o in self.recent_kf_obs if (obs.t_ns - o.t_ns) * 1e-9 <= cfg.zero_velocity_baseline_s
        ]
        flows = [median_flow_px(obs, o, self.focal_px) for o in ((self.recent_kf_obs or [last_kf_obs])[0], last_kf_obs)]
        self.recent_kf_obs.append(obs)
        flow_still = all(shared >= 5 and flow < cfg.still_flow_px for flow, shared in flows)
        if flow_still and self._imu_still(imu, obs.t_ns):
            sigma = cfg.zero_velocity_sigma_mps
            graph.add(gtsam.PriorFactorVector(V(k), np.zeros(3), gtsam.noiseModel.Isotropic.Sigma(3, sigma)))
            if cfg.zero_rotation_sigma_rad > 0:  # the position is the zero-velocity prior's, the rotation this's
                sigmas = np.r_[np.full(3, cfg.zero_rotation_sigma_rad), np.full(3, UNCONSTRAINED_M)]
                noise = gtsam.noiseModel.Diagonal.Sigmas(sigmas)
                graph.add(gtsam.BetweenFactorPose3(X(k - 1), X(k), gtsam.Pose3(), noise))
            self.zero_velocity_times_s.append(t_s)
            if self.moved:
                self.still_after_motion.add(k)
            return True
        self.moved = True
        return False

    def _imu_still(self, imu: ImuBatch, t_ns: int) -> bool:
        """IMU spread over the stillness baseline within its modelled noise (see `imu_spread_within_noise`)."""
        cfg = self.cfg
        window = imu.between(t_ns - int(cfg.zero_velocity_baseline_s * 1e9), t_ns + 1)
        return imu_spread_within_noise(window, self.gyro_sigma, self.accel_sigma, cfg.zero_velocity_imu_sigmas)

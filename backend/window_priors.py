"""Priors the estimator puts on the sliding window: on the first keyframe of a start, on the keyframe a reset
restarts from, and one weak pose prior kept on whichever keyframe is currently the oldest in the window (tight in
position while that keyframe stands still mid-run)."""

from __future__ import annotations

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V, X

from mdvio.backend.config import HealthConfig, PriorConfig


def _sigmas(rot: float, pos: float) -> gtsam.noiseModel.Base:
    return gtsam.noiseModel.Diagonal.Sigmas(np.r_[np.full(3, rot), np.full(3, pos)])


def _first_pose_noise(R_W_B: np.ndarray, tilt_sigma: float, yaw_sigma: float, pos_sigma: float):
    """Prior noise on the first pose: yaw and position are gauge (tight), roll/pitch only as good as the
    gravity estimate (`tilt_sigma`). Pose3's rotation tangent is in the body frame, where world yaw is `R^T e_z`."""
    u = R_W_B.T @ np.array([0.0, 0.0, 1.0])
    cov = np.zeros((6, 6))
    cov[:3, :3] = tilt_sigma**2 * np.eye(3) + (yaw_sigma**2 - tilt_sigma**2) * np.outer(u, u)
    cov[3:, 3:] = pos_sigma**2 * np.eye(3)
    return gtsam.noiseModel.Gaussian.Covariance(cov)


class WindowPriors:
    """Builds the window's prior factors and tracks the oldest-pose prior, which moves with the window."""

    def __init__(self, cfg: PriorConfig, health: HealthConfig) -> None:
        """`health` holds the priors a reset restarts from (`add_reset`)."""
        self.cfg, self.health = cfg, health
        self.oldest_prior: tuple[int, int] | None = None  # (keyframe, factor index) of the oldest-pose prior

    def restart(self) -> None:
        """A new smoother holds no oldest-pose prior yet."""
        self.oldest_prior = None

    def _bias_noise(self) -> gtsam.noiseModel.Base:
        cfg = self.cfg
        bias_sigmas = np.r_[np.full(3, cfg.prior_bias_accel_sigma), np.full(3, cfg.prior_bias_gyro_sigma)]
        return gtsam.noiseModel.Diagonal.Sigmas(bias_sigmas)

    def add_start(
        self,
        graph: gtsam.NonlinearFactorGraph,
        k: int,
        T_W_B: np.ndarray,
        v_W: np.ndarray,
        bias: gtsam.imuBias.ConstantBias,
        static: bool,
    ) -> None:
        """Pose, velocity and bias priors on a start's first keyframe `k`; a static start's are the tighter."""
        cfg = self.cfg
        v_sigma = cfg.prior_velocity_sigma_mps if static else cfg.init_velocity_sigma_mps
        tilt_sigma = cfg.prior_tilt_sigma_rad if static else cfg.init_tilt_sigma_rad
        noise = _first_pose_noise(T_W_B[:3, :3], tilt_sigma, cfg.prior_yaw_sigma_rad, cfg.prior_pose_pos_sigma_m)
        graph.add(gtsam.PriorFactorPose3(X(k), gtsam.Pose3(T_W_B), noise))
        graph.add(gtsam.PriorFactorVector(V(k), v_W, gtsam.noiseModel.Isotropic.Sigma(3, v_sigma)))
        graph.add(gtsam.PriorFactorConstantBias(B(k), bias, self._bias_noise()))

    def add_reset(
        self,
        graph: gtsam.NonlinearFactorGraph,
        k: int,
        pose: gtsam.Pose3,
        velocity: np.ndarray,
        bias: gtsam.imuBias.ConstantBias,
    ) -> None:
        """Pose, velocity and bias priors on keyframe `k`, where a reset restarts the smoother."""
        cfg = self.health
        graph.add(gtsam.PriorFactorPose3(X(k), pose, _sigmas(cfg.reset_pose_sigma_rad, cfg.reset_pose_sigma_m)))
        graph.add(
            gtsam.PriorFactorVector(V(k), velocity, gtsam.noiseModel.Isotropic.Sigma(3, cfg.reset_velocity_sigma_mps))
        )
        graph.add(gtsam.PriorFactorConstantBias(B(k), bias, self._bias_noise()))

    def add_oldest_pose(
        self,
        graph: gtsam.NonlinearFactorGraph,
        k_oldest: int,
        estimate: gtsam.Values,
        remove: list[int],
        still: bool = False,
    ) -> bool:
        """Keep one weak prior on the oldest pose in the window, at its current estimate (conditioning).

        `still`: that keyframe stands still (mid-run): its position prior is `oldest_still_pos_sigma_m`. The
        window's absolute position is held by the marginal alone, which is broad, so without it the window of a
        still body slides against the poses it already gave out, most when the body moves off again
        (`python bench/bench_hard_motion.py --cases stops`).

        Appends the previous one's factor index to `remove`; True when a prior was added as `graph`'s last factor,
        whose smoother index goes to `oldest_added` once the update has run."""
        if self.oldest_prior is not None and self.oldest_prior[0] == k_oldest:
            return False
        if not estimate.exists(X(k_oldest)):
            return False
        if self.oldest_prior is not None:
            remove.append(self.oldest_prior[1])
        cfg = self.cfg
        pos_sigma = cfg.oldest_pose_pos_sigma_m
        if still and cfg.oldest_still_pos_sigma_m > 0:
            pos_sigma = cfg.oldest_still_pos_sigma_m
        noise = _sigmas(cfg.oldest_pose_rot_sigma_rad, pos_sigma)
        graph.add(gtsam.PriorFactorPose3(X(k_oldest), estimate.atPose3(X(k_oldest)), noise))
        return True

    def oldest_added(self, k_oldest: int, factor_index: int) -> None:
        """The prior `add_oldest_pose` added on `k_oldest` is in the smoother as factor `factor_index`."""
        self.oldest_prior = (k_oldest, factor_index)

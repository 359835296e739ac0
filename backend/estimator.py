"""Sliding-window visual-inertial odometry: CombinedImuFactor + smart projection factors in an
`IncrementalFixedLagSmoother`, keyframe states `X(k)` pose, `V(k)` velocity, `B(k)` IMU bias.

Non-keyframes get their pose by IMU propagation from the latest keyframe estimate, so every camera frame after
initialization has a `StateEstimate`. Solver failures and diverging states reset the smoother from the last good
state; poses already returned are never revised.

Besides those causal poses, `pop_smoothed` hands out each keyframe's fixed-lag smoothed estimate: its value when
it leaves the window (`lag_s` later, after every track that saw it had its say), and `finish` the window's at the
end. On the synthetic 60 s benchmark (140 tracks, seeds 1-10) they score 0.054 m mean ATE from static starts,
the causal poses 0.058; from moving starts 0.049 and 0.056.
"""

from __future__ import annotations

import time

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V, X
from mdvio.backend.config import BackendConfig
from mdvio.backend.imu_preintegration import integrate, make_pim, preintegration_params
from mdvio.backend.initialization import Initializer, InitResult, anchored, imu_spread_within_noise
from mdvio.backend.keyframes import KeyframePolicy, median_flow_px
from mdvio.backend.recovery import FailureLog, divergence_reason
from mdvio.backend.smart_factor_book import SmartFactorBook
from mdvio.calib.imu_noise import ImuNoise

from mdvio.types import FrameObservations, ImuBatch, StateEstimate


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


def _bias(bias_gyro: np.ndarray, bias_accel: np.ndarray) -> gtsam.imuBias.ConstantBias:
    return gtsam.imuBias.ConstantBias(np.asarray(bias_accel, float), np.asarray(bias_gyro, float))


class VioEstimator:
    """Feed IMU with `add_imu`, then frames in time order with `add_frame`; read `report()` at the end."""

    def __init__(
        self,
        T_B_C: np.ndarray,
        imu_noise: ImuNoise,
        config: BackendConfig | None = None,
        T_B_C1: np.ndarray | None = None,
    ) -> None:
        """`T_B_C`: the (left) camera in the body frame; `T_B_C1`: the right camera for stereo, None in mono."""
        self.cfg = config or BackendConfig()
        self.T_B_C = np.asarray(T_B_C, dtype=float)
        self.gravity = imu_noise.gravity
        self.params = preintegration_params(imu_noise, self.cfg.imu_noise_scale, self.cfg.integration_sigma)
        # Modelled white noise of one sample (continuous density * sqrt(rate)), for the stillness test.
        scaled = imu_noise.scaled(self.cfg.imu_noise_scale)
        self.gyro_sigma = scaled.gyro_noise_density * np.sqrt(imu_noise.rate_hz)
        self.accel_sigma = scaled.accel_noise_density * np.sqrt(imu_noise.rate_hz)
        self.initializer = Initializer(self.T_B_C, self.gravity, self.cfg, (self.gyro_sigma, self.accel_sigma))
        self.imu = ImuBatch(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)))
        self.policy = KeyframePolicy(self.cfg)
        self.T_B_C1 = None if T_B_C1 is None else np.asarray(T_B_C1, dtype=float)
        self.book = SmartFactorBook(self.T_B_C, self.cfg, self.T_B_C1)
        self.failures = FailureLog()
        self.init_mode: str | None = None
        self.anchor_T_W_B: np.ndarray | None = None  # last trusted pose; a re-initialization continues from it
        self.init_t_ns: int | None = None
        self.t0_ns: int | None = None
        self.kf = -1
        self.kf_t_s: dict[int, float] = {}
        self.published_kf_ns: dict[int, int] = {}  # keyframes given out causally, not yet as smoothed -> stamp
        self.smoothed: list[StateEstimate] = []  # smoothed keyframe estimates not yet popped
        self.n_smoothed = 0
        self.last_kf_obs: FrameObservations | None = None
        self.recent_kf_obs: list[FrameObservations] = []  # keyframes of the last zero_velocity_baseline_s
        self.timings_ms: list[float] = []
        self.window_sizes: list[int] = []
        self.factor_counts: list[int] = []
        self.n_zero_velocity = 0
        self.zero_velocity_times_s: list[float] = []  # sequence time of each zero-velocity prior, s
        self.smoother = None

    # ------------------------------------------------------------------ public API

    def add_imu(self, imu: ImuBatch) -> None:
        """Append IMU samples (time-ordered, later than any given before)."""
        if len(imu) == 0:
            return
        if len(self.imu) and imu.t_ns[0] <= self.imu.t_ns[-1]:
            keep = imu.t_ns > self.imu.t_ns[-1]
            imu = ImuBatch(imu.t_ns[keep], imu.gyro[keep], imu.accel[keep])
        self.imu = ImuBatch(
            np.concatenate([self.imu.t_ns, imu.t_ns]),
            np.concatenate([self.imu.gyro, imu.gyro]),
            np.concatenate([self.imu.accel, imu.accel]),
        )

    def add_frame(self, obs: FrameObservations) -> list[StateEstimate]:
        """Process one camera frame; returns the estimates it produced (none before initialization)."""
        if self.t0_ns is None:
            self.t0_ns = obs.t_ns
        if self.smoother is None:
            result = self.initializer.add_frame(obs, self.imu)
            return self._start(result) if result is not None else []
        integrate(self.pim, self.imu, self.pim_t_ns, obs.t_ns)
        self.pim_t_ns = obs.t_ns
        if self.policy.is_keyframe(obs, self.last_kf_obs):
            state = self._add_keyframe(obs)
            return [] if state is None else [state]
        nav = self.pim.predict(self.nav, self.bias)
        return [self._estimate(obs.t_ns, nav, self.bias, False)]

    def pop_smoothed(self) -> list[StateEstimate]:
        """Keyframe estimates that became final since the last call (time order): each as the window last saw it.

        A keyframe lost to a divergence has none: its window's estimate is what diverged."""
        out, self.smoothed = self.smoothed, []
        return out

    def finish(self) -> list[StateEstimate]:
        """At the end of the input: the keyframes still in the window become final too; returns what is left."""
        self._release(list(self.published_kf_ns))
        return self.pop_smoothed()

    @property
    def initialized(self) -> bool:
        """Whether the estimator has started producing poses."""
        return self.smoother is not None

    def report(self) -> dict:
        """Summary for report.json: keyframes, window, per-keyframe timing, init, failures."""
        t = np.array(self.timings_ms) if self.timings_ms else np.zeros(1)
        return {
            "keyframes": self.kf + 1,
            "window_keyframes_median": float(np.median(self.window_sizes)) if self.window_sizes else 0.0,
            "smart_factors_median": float(np.median(self.factor_counts)) if self.factor_counts else 0.0,
            "backend_ms_median": round(float(np.median(t)), 3),
            "backend_ms_p95": round(float(np.percentile(t, 95)), 3),
            "lag_s": self.cfg.lag_s,
            "init_mode": self.init_mode,
            "init_t_s": None if self.init_t_ns is None else round((self.init_t_ns - self.t0_ns) * 1e-9, 4),
            "init_attempts_moving": self.initializer.attempts,
            "zero_velocity_keyframes": self.n_zero_velocity,
            "outlier_observations": self.book.n_outliers,
            "smoothed_keyframes": self.n_smoothed,
            "failures": self.failures.events,
            "resets": self.failures.n_resets,
        }

    # ------------------------------------------------------------------ start / reset

    def _rel_s(self, t_ns: int) -> float:
        return (t_ns - self.t0_ns) * 1e-9

    def _new_smoother(self) -> None:
        isam = gtsam.ISAM2Params()
        isam.setRelinearizeThreshold(self.cfg.relinearize_threshold)
        isam.relinearizeSkip = 1
        isam.findUnusedFactorSlots = True
        self.smoother = gtsam.IncrementalFixedLagSmoother(self.cfg.lag_s, isam)
        self.oldest_prior: tuple[int, int] | None = None  # (keyframe, factor index)
        self.estimate = gtsam.Values()

    def _start(self, init: InitResult) -> list[StateEstimate]:
        """Insert the initial keyframe(s) with priors, IMU factors between them and their tracks."""
        cfg = self.cfg
        if self.anchor_T_W_B is not None:
            init = anchored(init, self.anchor_T_W_B)
        self._new_smoother()
        bias = _bias(init.bias_gyro, init.bias_accel)
        graph, values, stamps = gtsam.NonlinearFactorGraph(), gtsam.Values(), {}
        first_kf = self.kf + 1
        static = init.mode == "static"
        v_sigma = cfg.prior_velocity_sigma_mps if static else cfg.init_velocity_sigma_mps
        tilt_sigma = cfg.prior_tilt_sigma_rad if static else cfg.init_tilt_sigma_rad
        for i, (frame, T_W_B, v_W) in enumerate(zip(init.frames, init.T_W_B, init.v_W, strict=True)):
            k = self.kf + 1
            if i == 0:
                yaw_sigma, pos_sigma = cfg.prior_yaw_sigma_rad, cfg.prior_pose_pos_sigma_m
                noise = _first_pose_noise(T_W_B[:3, :3], tilt_sigma, yaw_sigma, pos_sigma)
                graph.add(gtsam.PriorFactorPose3(X(k), gtsam.Pose3(T_W_B), noise))
                graph.add(gtsam.PriorFactorVector(V(k), v_W, gtsam.noiseModel.Isotropic.Sigma(3, v_sigma)))
                bias_sigmas = np.r_[np.full(3, cfg.prior_bias_accel_sigma), np.full(3, cfg.prior_bias_gyro_sigma)]
                graph.add(gtsam.PriorFactorConstantBias(B(k), bias, gtsam.noiseModel.Diagonal.Sigmas(bias_sigmas)))
            else:
                pim = make_pim(self.params, bias)
                integrate(pim, self.imu, init.frames[i - 1].t_ns, frame.t_ns)
                graph.add(gtsam.CombinedImuFactor(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), B(k), pim))
            values.insert(X(k), gtsam.Pose3(T_W_B))
            values.insert(V(k), np.asarray(v_W, float))
            values.insert(B(k), bias)
            self._stamp(stamps, k, frame.t_ns)
            self.book.add_observations(k, frame.track_ids, frame.xy, frame.xy_right)
            self.kf = k
            self.estimate.insert(X(k), gtsam.Pose3(T_W_B))
        try:  # priors and IMU only: well posed, yet a loose velocity prior can leave Cholesky short of rank
            self.smoother.update(graph, values, stamps)
            self._refresh_estimate()
        except RuntimeError as err:
            detail = f"start: {type(err).__name__}: {' '.join(str(err).split())[:100]}"
            self._reinitialize(init.frames[-1], detail, kind="solver")
            return []
        if self.init_mode is None:
            self.init_mode, self.init_t_ns = init.mode, init.frames[-1].t_ns
        if not static:
            self._refine_start(range(first_kf, self.kf + 1), init.frames[-1].t_ns)
        self.last_kf_obs = init.frames[-1]
        self.recent_kf_obs = list(init.frames)
        self._reset_pim(init.frames[-1].t_ns)
        return [
            self._keyframe_estimate(k, f.t_ns) for k, f in zip(range(first_kf, self.kf + 1), init.frames, strict=True)
        ]

    def _refine_start(self, keyframes: range, t_ns: int) -> None:
        """Bundle-adjust a moving start before its poses go out: the alignment's scale is a few % off at 1 px
        track noise (it was half the truth before the alignment was tied to the first frame); the window's
        tracks and IMU factors, iterated, fix most of it."""
        poses = {k: self.estimate.atPose3(X(k)).matrix() for k in keyframes}
        plan = self.book.plan(poses)
        try:
            self.smoother.update(plan.graph, gtsam.Values(), {}, [])
            self.book.commit(plan, list(self.smoother.getISAM2Result().getNewFactorsIndices()))
            for _ in range(self.cfg.init_refine_iterations):
                self.smoother.update()
        except RuntimeError as err:  # a poorly posed start: go on with the alignment's states
            self.failures.record(self._rel_s(t_ns), "solver", f"start refinement: {err}"[:120], "skipped")
        self._refresh_estimate()

    def _reset(self, obs: FrameObservations, nav: gtsam.NavState, kind: str, detail: str) -> StateEstimate:
        """Restart the smoother at keyframe `self.kf` from `nav` and the last good bias."""
        cfg = self.cfg
        self.failures.record(self._rel_s(obs.t_ns), kind, detail, "reset")
        bias = self.good_bias
        self._release(list(self.published_kf_ns))  # the failed update left the last good estimate in place
        self._new_smoother()
        k = self.kf
        graph, values, stamps = gtsam.NonlinearFactorGraph(), gtsam.Values(), {}
        pose = nav.pose()
        graph.add(gtsam.PriorFactorPose3(X(k), pose, _sigmas(cfg.reset_pose_sigma_rad, cfg.reset_pose_sigma_m)))
        graph.add(
            gtsam.PriorFactorVector(
                V(k), nav.velocity(), gtsam.noiseModel.Isotropic.Sigma(3, cfg.reset_velocity_sigma_mps)
            )
        )
        bias_sigmas = np.r_[np.full(3, cfg.prior_bias_accel_sigma), np.full(3, cfg.prior_bias_gyro_sigma)]
        graph.add(gtsam.PriorFactorConstantBias(B(k), bias, gtsam.noiseModel.Diagonal.Sigmas(bias_sigmas)))
        values.insert(X(k), pose)
        values.insert(V(k), nav.velocity())
        values.insert(B(k), bias)
        self._stamp(stamps, k, obs.t_ns)
        self.book.forget_factors(k)
        self.smoother.update(graph, values, stamps)
        self._refresh_estimate()
        self.last_kf_obs = obs
        self.recent_kf_obs = [obs]
        self._reset_pim(obs.t_ns)
        return self._keyframe_estimate(k, obs.t_ns)

    def _reinitialize(self, obs: FrameObservations, reason: str, kind: str = "divergence") -> None:
        """A diverged state (or a start the solver rejected) cannot seed its own recovery (restarting from it
        diverges again and again): drop the smoother and its factors, and initialise anew from the next frames,
        continuing from the last trusted pose (`anchor_T_W_B`). Frames until then get no pose."""
        self.failures.record(self._rel_s(obs.t_ns), kind, reason, "reinitialize")
        self.smoother = None
        self.kf_t_s.clear()
        self.published_kf_ns.clear()
        self.book = SmartFactorBook(self.T_B_C, self.cfg, self.T_B_C1)
        self.initializer = Initializer(self.T_B_C, self.gravity, self.cfg, (self.gyro_sigma, self.accel_sigma))
        self.good_bias = gtsam.imuBias.ConstantBias()
        return None

    # ------------------------------------------------------------------ keyframes

    def _stamp(self, stamps: dict, k: int, t_ns: int) -> None:
        t_s = self._rel_s(t_ns)
        self.kf_t_s[k] = t_s
        for key in (X(k), V(k), B(k)):
            stamps[key] = t_s

    def _reset_pim(self, t_ns: int) -> None:
        self.pim = make_pim(self.params, self.bias)
        self.pim_t_ns = t_ns

    def _refresh_estimate(self) -> None:
        self.estimate = self.smoother.calculateEstimate()
        k = self.kf
        self.nav = gtsam.NavState(self.estimate.atPose3(X(k)), self.estimate.atVector(V(k)))
        self.bias = self.estimate.atConstantBias(B(k))
        self.good_bias = self.bias

    def _add_keyframe(self, obs: FrameObservations) -> StateEstimate | None:
        tic = time.perf_counter()
        cfg = self.cfg
        k_prev, k = self.kf, self.kf + 1
        predicted = self.pim.predict(self.nav, self.bias)
        graph, values, stamps = gtsam.NonlinearFactorGraph(), gtsam.Values(), {}
        graph.add(gtsam.CombinedImuFactor(X(k_prev), V(k_prev), X(k), V(k), B(k_prev), B(k), self.pim))
        self._add_zero_velocity(graph, obs, k)
        values.insert(X(k), predicted.pose())
        values.insert(V(k), predicted.velocity())
        values.insert(B(k), self.bias)
        self._stamp(stamps, k, obs.t_ns)
        self.kf = k
        # Keyframes older than this leave the window in this very update: no factor may keep them (issue 1976).
        t_cut = self.kf_t_s[k] - cfg.lag_s
        window = [i for i in self.kf_t_s if self.kf_t_s[i] >= t_cut + 1e-6]
        k_oldest = min(window)
        leaving = [i for i in self.kf_t_s if i < k_oldest]
        self._release(leaving)
        for i in leaving:
            del self.kf_t_s[i]
        remove = self.book.landmark_leaving(k_oldest, self.estimate, graph, values, stamps, self.kf_t_s)
        self.book.drop_keyframes_before(k_oldest)
        self.book.add_observations(k, obs.track_ids, obs.xy, obs.xy_right)
        poses = {i: self.estimate.atPose3(X(i)).matrix() for i in window if self.estimate.exists(X(i))}
        poses[k] = predicted.pose().matrix()
        self.book.extend_landmarks(k, poses[k], self.estimate, values, graph, stamps, self.kf_t_s[k])
        plan = self.book.plan(poses)
        remove += plan.remove_indices
        prior_added = self._oldest_pose_prior(graph, k_oldest, remove)
        n_fixed = graph.size()
        for i in range(plan.graph.size()):
            graph.add(plan.graph.at(i))
        try:
            self.smoother.update(graph, values, stamps, remove)
        except RuntimeError as err:  # IndeterminantLinearSystemException and friends
            detail = f"{type(err).__name__}: {' '.join(str(err).split())[:120] or '(no message)'}"
            return self._reset(obs, predicted, "solver", detail)
        new_indices = list(self.smoother.getISAM2Result().getNewFactorsIndices())
        if prior_added:
            self.oldest_prior = (k_oldest, int(new_indices[n_fixed - 1]))
        self.book.commit(plan, new_indices[n_fixed:])
        self._refresh_estimate()
        reason = divergence_reason(self.nav.velocity(), self.bias.gyroscope(), self.bias.accelerometer(), cfg)
        if reason:
            return self._reinitialize(obs, reason)
        self.anchor_T_W_B = self.nav.pose().matrix()
        self.last_kf_obs = obs
        self._reset_pim(obs.t_ns)
        self.timings_ms.append((time.perf_counter() - tic) * 1e3)
        self.window_sizes.append(len(window))
        self.factor_counts.append(self.book.n_factors)
        return self._keyframe_estimate(k, obs.t_ns)

    def _add_zero_velocity(self, graph: gtsam.NonlinearFactorGraph, obs: FrameObservations, k: int) -> None:
        """While the image does not move, velocity and accel bias are barely observable: pin velocity to zero."""
        cfg = self.cfg
        self.recent_kf_obs = [
            o for o in self.recent_kf_obs if (obs.t_ns - o.t_ns) * 1e-9 <= cfg.zero_velocity_baseline_s
        ]
        flows = [
            median_flow_px(obs, o, cfg.focal_px)
            for o in ((self.recent_kf_obs or [self.last_kf_obs])[0], self.last_kf_obs)
        ]
        self.recent_kf_obs.append(obs)
        flow_still = all(shared >= 5 and flow < cfg.still_flow_px for flow, shared in flows)
        if flow_still and self._imu_still(obs.t_ns):
            sigma = cfg.zero_velocity_sigma_mps
            graph.add(gtsam.PriorFactorVector(V(k), np.zeros(3), gtsam.noiseModel.Isotropic.Sigma(3, sigma)))
            self.n_zero_velocity += 1
            self.zero_velocity_times_s.append(self._rel_s(obs.t_ns))

    def _imu_still(self, t_ns: int) -> bool:
        """IMU spread over the stillness baseline within its modelled noise (see `imu_spread_within_noise`)."""
        cfg = self.cfg
        window = self.imu.between(t_ns - int(cfg.zero_velocity_baseline_s * 1e9), t_ns + 1)
        return imu_spread_within_noise(window, self.gyro_sigma, self.accel_sigma, cfg.zero_velocity_imu_sigmas)

    def _oldest_pose_prior(self, graph: gtsam.NonlinearFactorGraph, k_oldest: int, remove: list[int]) -> bool:
        """Keep one weak prior on the oldest pose in the window, at its current estimate (conditioning)."""
        if self.oldest_prior is not None and self.oldest_prior[0] == k_oldest:
            return False
        if not self.estimate.exists(X(k_oldest)):
            return False
        if self.oldest_prior is not None:
            remove.append(self.oldest_prior[1])
        cfg = self.cfg
        noise = _sigmas(cfg.oldest_pose_rot_sigma_rad, cfg.oldest_pose_pos_sigma_m)
        graph.add(gtsam.PriorFactorPose3(X(k_oldest), self.estimate.atPose3(X(k_oldest)), noise))
        return True

    # ------------------------------------------------------------------ outputs

    def _keyframe_estimate(self, k: int, t_ns: int) -> StateEstimate:
        self.published_kf_ns[k] = t_ns
        return self._window_estimate(k, t_ns)

    def _window_estimate(self, k: int, t_ns: int) -> StateEstimate:
        nav = gtsam.NavState(self.estimate.atPose3(X(k)), self.estimate.atVector(V(k)))
        return self._estimate(t_ns, nav, self.estimate.atConstantBias(B(k)), True)

    def _release(self, keyframes: list[int]) -> None:
        """Queue the current estimates of these published keyframes as their smoothed ones (once each)."""
        for k in sorted(keyframes):
            t_ns = self.published_kf_ns.pop(k, None)
            if t_ns is not None and self.estimate.exists(X(k)):
                self.smoothed.append(self._window_estimate(k, t_ns))
                self.n_smoothed += 1

    @staticmethod
    def _estimate(t_ns: int, nav: gtsam.NavState, bias, is_keyframe: bool) -> StateEstimate:
        return StateEstimate(
            t_ns=int(t_ns),
            T_W_B=nav.pose().matrix(),
            v_W=np.asarray(nav.velocity(), float).copy(),
            bias_gyro=np.asarray(bias.gyroscope(), float).copy(),
            bias_accel=np.asarray(bias.accelerometer(), float).copy(),
            is_keyframe=is_keyframe,
        )

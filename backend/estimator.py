"""Sliding-window visual-inertial odometry: CombinedImuFactor + smart projection factors in an
`IncrementalFixedLagSmoother`, keyframe states `X(k)` pose, `V(k)` velocity, `B(k)` IMU bias.

Non-keyframes get their pose by IMU propagation from the latest keyframe estimate, so every camera frame after
initialization has a `StateEstimate`. Solver failures and diverging states reset the smoother from the last good
state; poses already returned are never revised.

Besides those causal poses, `pop_smoothed` hands out each keyframe's fixed-lag smoothed estimate: its value when
it leaves the window (`lag_s` later, after every track that saw it had its say), and `finish` the window's at the
end. Having heard those later tracks, they are the more accurate ones; `bench/bench_backend_seeds.py` scores both.

`VioEstimator` runs the smoother and its keyframes; it composes the concerns around them: stillness
(`stillness.StillnessDetector`), priors (`window_priors.WindowPriors`), the smoothed-output queue
(`smoothed_output.SmoothedOutput`) and the report's run statistics (`estimator_stats.EstimatorStats`).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections import deque

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V, X

from mdvio.backend.config import BackendConfig
from mdvio.backend.consistency import ConsistencyWatch
from mdvio.backend.estimator_stats import EstimatorStats
from mdvio.backend.imu_gaps import imu_gap_between
from mdvio.backend.imu_preintegration import integrate, make_pim, preintegration_params
from mdvio.backend.initialization import Initializer, InitResult, anchored
from mdvio.backend.keyframes import KeyframePolicy
from mdvio.backend.motion_belief import MotionBelief
from mdvio.backend.motion_evidence import TrackMotionTest
from mdvio.backend.recovery import FailureLog, divergence_reason
from mdvio.backend.report import BackendReport
from mdvio.backend.smart_factor_book import GraphEdits, SmartFactorBook, Stamps
from mdvio.backend.smoothed_output import SmoothedOutput, state_estimate, window_estimate
from mdvio.backend.stillness import StillnessDetector
from mdvio.backend.window_priors import WindowPriors
from mdvio.calib.imu_noise import ImuNoise
from mdvio.stream_limits import IMU_SPLIT_GAP_S
from mdvio.types import FrameObservations, ImuBatch, StateEstimate

log = logging.getLogger(__name__)

BACKFILL_FRAMES = 16  # how far back a backfill may reach, frames (MD-Net's verdicts come a few frames late)
# a moving start's scale sigma above this is said: the streets' good starts had 0.004-0.055, one that strayed
# 1.8 m 0.12 (docs/results.md, "Moving starts")
UNCERTAIN_START_SCALE = 0.08

# The focal length (px) for callers with no camera calibration to take it from: the simulated scenarios and tests
# (they have always converted the pixel tunables with it, whatever their simulated camera's) and track files without
# intrinsics.
NOMINAL_FOCAL_PX = 460.0


def _bias(bias_gyro: np.ndarray, bias_accel: np.ndarray) -> gtsam.imuBias.ConstantBias:
    return gtsam.imuBias.ConstantBias(np.asarray(bias_accel, float), np.asarray(bias_gyro, float))


def _apply_edits(
    edits: list[GraphEdits], graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, stamps: Stamps
) -> list[int]:
    """Add the book's `edits` to this update's `graph`, `values` and `stamps`, one after the other (a later edit's
    stamp of a key wins); returns the smoother indices of the factors they remove."""
    remove: list[int] = []
    for edit in edits:
        graph.push_back(edit.factors)
        values.insert(edit.values)
        stamps.update(edit.stamps)
        remove += edit.remove_indices
    return remove


class VioEstimator:
    """Feed IMU with `add_imu`, then frames in time order with `add_frame`; read `report()` at the end."""

    pim_t_ns: int  # where `pim`'s integration ends; set with `pim` by `_reset_pim`

    def __init__(
        self,
        T_B_C: np.ndarray,
        focal_px: float,
        imu_noise: ImuNoise,
        config: BackendConfig | None = None,
        T_B_C1: np.ndarray | None = None,
        motion_evidence: bool = False,
    ) -> None:
        """`T_B_C`: the (left) camera in the body frame; `focal_px`: its focal length, px (calibration: what turns
        the config's pixel tunables into normalised units); `T_B_C1`: the right camera for stereo, None in mono.
        `motion_evidence`: the frontend sends every track it does not drop as unstable, with its class
        probabilities, and the motion belief (`backend.motion_belief`) decides which ones the smoother uses."""
        self.cfg = config or BackendConfig()
        self.T_B_C = np.asarray(T_B_C, dtype=float)
        self.focal_px = float(focal_px)
        self.gravity = imu_noise.gravity
        imu_cfg = self.cfg.imu
        scaled = imu_noise.scaled(imu_cfg.imu_noise_scale)
        gyro = scaled.gyro_noise_density * imu_cfg.gyro_noise_scale
        self.params = preintegration_params(
            dataclasses.replace(scaled, gyro_noise_density=gyro), integration_sigma=imu_cfg.integration_sigma
        )
        # Modelled white noise of one sample (continuous density * sqrt(rate)): both stillness tests use it.
        self.imu_sigmas = (
            scaled.gyro_noise_density * np.sqrt(imu_noise.rate_hz),
            scaled.accel_noise_density * np.sqrt(imu_noise.rate_hz),
        )
        self.initializer = self._new_initializer()
        self.imu = ImuBatch(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)))
        self.policy = KeyframePolicy(self.cfg.window, self.focal_px)
        self.T_B_C1 = None if T_B_C1 is None else np.asarray(T_B_C1, dtype=float)
        self.book = SmartFactorBook(self.T_B_C, self.focal_px, self.cfg.vision, self.T_B_C1)
        self.failures = FailureLog()
        self.stillness = StillnessDetector(self.cfg.stillness, self.focal_px, *self.imu_sigmas)
        self.priors = WindowPriors(self.cfg.priors, self.cfg.health)
        self.output = SmoothedOutput()
        self.stats = EstimatorStats()
        self.consistency = ConsistencyWatch(self.cfg.health)
        self.anchor_T_W_B: np.ndarray | None = None  # last trusted pose; a re-initialization continues from it
        self.t0_ns: int | None = None
        self.kf = -1
        self.kf_t_s: dict[int, float] = {}
        self.last_kf_obs: FrameObservations | None = None
        self.smoother: gtsam.IncrementalFixedLagSmoother | None = None
        self.estimate = gtsam.Values()  # the window's values: empty until the first start (`finish` may come first)
        self.prev_frame_t_ns: int | None = None
        self.gap_end_ns = np.iinfo(np.int64).min  # the end of the last IMU gap the run was split at
        self.frames_in_imu_gap = 0
        self.belief = MotionBelief(self.cfg.motion) if motion_evidence else None
        self.motion_test = TrackMotionTest(self.T_B_C, self.focal_px, self.cfg.motion)
        self.admitted_ids = np.zeros(0, np.int64)  # the newest frame's tracks the estimator used
        # the keyframe each recent frame became (None: not one), newest last: where a backfill's observations go
        self.recent_keyframes: deque[int | None] = deque(maxlen=BACKFILL_FRAMES)
        # the newest keyframe's state and the IMU preintegrated since it: set by every start, refreshed at each keyframe
        self.nav = gtsam.NavState()
        self.bias = gtsam.imuBias.ConstantBias()
        self.good_bias = self.bias  # the last bias the health checks passed: a reset restarts from it
        self.pim = make_pim(self.params, self.bias)
        self.pim_t_ns = 0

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
        self._add_backfill(obs)
        states = self._add_frame(obs)
        self.recent_keyframes.append(self.kf if any(s.is_keyframe for s in states) else None)
        return states

    def _add_backfill(self, obs: FrameObservations) -> None:
        """The observations of `obs.backfill` that fell on keyframes still in the smoother join their tracks (the
        next keyframe's plan builds the factors). Not with the motion belief, whose tests see keyframes in order."""
        if obs.backfill is None or self.smoother is None or self.belief is not None:
            return
        frames_back, ids, xy = obs.backfill
        for back in np.unique(frames_back).tolist():
            k = self.recent_keyframes[-back] if 0 < back <= len(self.recent_keyframes) else None
            if k is not None and self.estimate.exists(X(k)):
                rows = frames_back == back
                self.book.add_observations(k, ids[rows], xy[rows])

    def _add_frame(self, obs: FrameObservations) -> list[StateEstimate]:
        if self.t0_ns is None:
            self.t0_ns = obs.t_ns
        self.admitted_ids = np.zeros(0, np.int64)
        if self._split_at_imu_gap(obs):
            return []
        if self.smoother is None:
            if self.belief is not None:  # no poses, so no evidence yet: the prior decides
                obs = obs.subset(self.belief.admit(obs.track_ids, obs.class_probs)[0])
            self.admitted_ids = obs.track_ids
            result = self.initializer.add_frame(obs, self.imu)
            return self._start(result) if result is not None else []
        integrate(self.pim, self.imu, self.pim_t_ns, obs.t_ns)
        self.pim_t_ns = obs.t_ns
        self.stats.record_frame(len(obs.track_ids))
        assert self.last_kf_obs is not None, "set by _start with the smoother"
        used = obs if self.belief is None else obs.subset(self.belief.gate(obs.track_ids, obs.class_probs))
        if self.policy.is_keyframe(used, self.last_kf_obs):
            state = self._add_keyframe(obs)
            return [] if state is None else [state]
        self.admitted_ids = used.track_ids
        nav = self.pim.predict(self.nav, self.bias)
        return [state_estimate(obs.t_ns, nav, self.bias, False)]

    def pop_smoothed(self) -> list[StateEstimate]:
        """Keyframe estimates that became final since the last call (time order): each as the window last saw it.

        A keyframe lost to a divergence has none: its window's estimate is what diverged."""
        return self.output.pop()

    def finish(self) -> list[StateEstimate]:
        """At the end of the input: the keyframes still in the window become final too; returns what is left."""
        self.output.release_all(self.estimate)
        return self.pop_smoothed()

    @property
    def initialized(self) -> bool:
        """Whether the estimator has started producing poses."""
        return self.smoother is not None

    @property
    def zero_velocity_times_s(self) -> list[float]:
        """Sequence time of each zero-velocity prior, s."""
        return self.stillness.zero_velocity_times_s

    def window_points(self) -> np.ndarray:
        """`(N, 3)` world points the window holds now (`SmartFactorBook.window_points`), for a viewer."""
        return self.book.window_points(self.estimate)

    def report(self) -> BackendReport:
        """Summary for report.json: keyframes, window, per-keyframe timing, init, failures."""
        stats = self.stats
        timing = stats.keyframe_summary()
        return BackendReport(
            keyframes=self.kf + 1,
            window_keyframes_median=timing["window_keyframes_median"],
            smart_factors_median=timing["smart_factors_median"],
            backend_ms_median=timing["backend_ms_median"],
            backend_ms_p95=timing["backend_ms_p95"],
            lag_s=self.cfg.window.lag_s,
            init_mode=stats.init_mode,
            init_t_s=None if stats.init_t_s is None else round(stats.init_t_s, 4),
            init_attempts_moving=self.initializer.attempts,
            init_scale_rel_sigma=None if (v := stats.init_scale_rel_sigma) is None else round(v, 4),
            zero_velocity_keyframes=self.stillness.n_zero_velocity,
            outlier_observations=self.book.n_outliers,
            smoothed_keyframes=self.output.n_smoothed,
            failures=list(self.failures.events),
            resets=self.failures.n_resets,
            frames_in_imu_gap=self.frames_in_imu_gap,
            initialized_at_end=self.initialized,
            rotation_innovation_deg_median=self.consistency.median_deg,
            inconsistent=[list(span) for span in self.consistency.intervals],
            inconsistent_s=self.consistency.inconsistent_s,
            inconsistent_share=self.consistency.inconsistent_share,
            mostly_inconsistent=self.consistency.mostly_inconsistent,
            inconsistent_at_end=self.consistency.unrecovered,
            motion_belief=None if self.belief is None else self.belief.summary(),
            no_parallax_s=round(self.stats.no_parallax_s, 3),
            frames_without_vision=self.stats.frames_without_vision,
        )

    # ------------------------------------------------------------------ start / reset

    def _split_at_imu_gap(self, obs: FrameObservations) -> bool:
        """Split the run at an IMU gap since the previous frame: the estimate so far is closed (its window's
        keyframes released as smoothed) and a new one initialises after the gap. True for a frame inside the gap,
        which has no IMU to place it with."""
        prev, self.prev_frame_t_ns = self.prev_frame_t_ns, obs.t_ns
        if prev is not None:
            gap = imu_gap_between(self.imu, prev, obs.t_ns, round(IMU_SPLIT_GAP_S * 1e9))
            if gap is not None and gap[1] > self.gap_end_ns:
                self.gap_end_ns = gap[1]
                detail = f"no IMU for {(gap[1] - gap[0]) * 1e-9:.3f} s"
                if self.smoother is not None:
                    self.output.release_all(self.estimate)
                    self._reinitialize(obs, detail, kind="imu_gap")
                else:
                    self.failures.record(self._rel_s(obs.t_ns), "imu_gap", detail, "restart initialization")
                    self.initializer = self._new_initializer()
        if obs.t_ns < self.gap_end_ns:
            self.frames_in_imu_gap += 1
            return True
        return False

    def _rel_s(self, t_ns: int) -> float:
        assert self.t0_ns is not None, "t0_ns is set by the first add_frame"
        return (t_ns - self.t0_ns) * 1e-9

    @property
    def _live(self) -> gtsam.IncrementalFixedLagSmoother:
        """The smoother: it exists from `_start` until `_reinitialize`, the span its callers run in."""
        assert self.smoother is not None, "no smoother before initialization"
        return self.smoother

    def _new_initializer(self) -> Initializer:
        return Initializer(self.T_B_C, self.focal_px, self.gravity, self.cfg, self.imu_sigmas)

    def _new_smoother(self) -> None:
        isam = gtsam.ISAM2Params()
        isam.setRelinearizeThreshold(self.cfg.window.relinearize_threshold)
        isam.relinearizeSkip = 1
        isam.findUnusedFactorSlots = True
        self.smoother = gtsam.IncrementalFixedLagSmoother(self.cfg.window.lag_s, isam)
        self.priors.restart()
        self.estimate = gtsam.Values()

    def _start(self, init: InitResult) -> list[StateEstimate]:
        """Insert the initial keyframe(s) with priors, IMU factors between them and their tracks."""
        if self.anchor_T_W_B is not None:
            init = anchored(init, self.anchor_T_W_B)
        self._new_smoother()
        bias = _bias(init.bias_gyro, init.bias_accel)
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        stamps: Stamps = {}
        first_kf = self.kf + 1
        static = init.mode == "static"
        for i, (frame, T_W_B, v_W) in enumerate(zip(init.frames, init.T_W_B, init.v_W, strict=True)):
            k = self.kf + 1
            if i == 0:
                self.priors.add_start(graph, k, T_W_B, v_W, bias, static)
            else:
                pim = make_pim(self.params, bias)
                integrate(pim, self.imu, init.frames[i - 1].t_ns, frame.t_ns)
                graph.add(gtsam.CombinedImuFactor(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), B(k), pim))
            values.insert(X(k), gtsam.Pose3(T_W_B))
            values.insert(V(k), np.asarray(v_W, float))
            values.insert(B(k), bias)
            self._stamp(stamps, k, frame.t_ns)
            self.book.add_observations(k, frame.track_ids, frame.xy, frame.xy_right)
            if self.belief is not None:
                self.motion_test.add(k, frame.track_ids, frame.xy)
            self.kf = k
            self.estimate.insert(X(k), gtsam.Pose3(T_W_B))
        try:  # priors and IMU only: well posed, yet a loose velocity prior can leave Cholesky short of rank
            self._live.update(graph, values, stamps)
            self._refresh_estimate()
        except RuntimeError as err:
            detail = f"start: {type(err).__name__}: {' '.join(str(err).split())[:100]}"
            self._reinitialize(init.frames[-1], detail, kind="solver")
            return []
        t_start_s = self._rel_s(init.frames[-1].t_ns)
        self.stats.record_start(init.mode, t_start_s, init.scale_rel_sigma)
        if init.scale_rel_sigma is not None and init.scale_rel_sigma > UNCERTAIN_START_SCALE:
            log.warning(
                "t=%.2f s: started moving on an uncertain scale (sigma %.0f %% of it): the first seconds may be off "
                "by metres until the window corrects them (a still start, or more acceleration, avoids it)",
                t_start_s, 100 * init.scale_rel_sigma,
            )  # fmt: skip
        self.consistency.restart(t_start_s)
        if not static:
            self._refine_start(range(first_kf, self.kf + 1), init.frames[-1].t_ns)
        self.last_kf_obs = init.frames[-1]
        self.stillness.restart(init.frames)
        self._reset_pim(init.frames[-1].t_ns)
        return [
            self._keyframe_estimate(k, f.t_ns) for k, f in zip(range(first_kf, self.kf + 1), init.frames, strict=True)
        ]

    def _refine_start(self, keyframes: range, t_ns: int) -> None:
        """Bundle-adjust a moving start before its poses go out: the linear alignment's scale is only roughly
        right at 1 px track noise; the window's tracks and IMU factors, iterated, fix most of it
        (`bench/bench_backend_seeds.py --starts moving`)."""
        poses = {k: self.estimate.atPose3(X(k)).matrix() for k in keyframes}
        plan = self.book.plan(poses)
        try:
            self._live.update(plan.graph, gtsam.Values(), {}, [])
            self.book.commit(plan, list(self._live.getISAM2Result().getNewFactorsIndices()))
            for _ in range(self.cfg.moving_start.init_refine_iterations):
                self._live.update()
        except RuntimeError as err:  # a poorly posed start: go on with the alignment's states
            self.failures.record(self._rel_s(t_ns), "solver", f"start refinement: {err}"[:120], "skipped")
        self._refresh_estimate()

    def _reset(self, obs: FrameObservations, nav: gtsam.NavState, kind: str, detail: str) -> StateEstimate:
        """Restart the smoother at keyframe `self.kf` from `nav` and the last good bias."""
        self.failures.record(self._rel_s(obs.t_ns), kind, detail, "reset")
        self.consistency.restart(self._rel_s(obs.t_ns))
        bias = self.good_bias
        self.output.release_all(self.estimate)  # the failed update left the last good estimate in place
        self._new_smoother()
        k = self.kf
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        stamps: Stamps = {}
        pose = nav.pose()
        self.priors.add_reset(graph, k, pose, nav.velocity(), bias)
        values.insert(X(k), pose)
        values.insert(V(k), nav.velocity())
        values.insert(B(k), bias)
        self._stamp(stamps, k, obs.t_ns)
        self.book.forget_factors(k)
        self._live.update(graph, values, stamps)
        self._refresh_estimate()
        self.last_kf_obs = obs
        self.stillness.restart([obs])
        self._reset_pim(obs.t_ns)
        return self._keyframe_estimate(k, obs.t_ns)

    def _reinitialize(self, obs: FrameObservations, reason: str, kind: str = "divergence") -> None:
        """A diverged state (or a start the solver rejected) cannot seed its own recovery (restarting from it
        diverges again and again): drop the smoother and its factors, and initialise anew from the next frames,
        continuing from the last trusted pose (`anchor_T_W_B`). Frames until then get no pose."""
        self.failures.record(self._rel_s(obs.t_ns), kind, reason, "reinitialize")
        self.consistency.restart(self._rel_s(obs.t_ns))
        self.smoother = None
        self.kf_t_s.clear()
        self.output.forget()
        self.book = SmartFactorBook(self.T_B_C, self.focal_px, self.cfg.vision, self.T_B_C1)
        self.initializer = self._new_initializer()
        self.good_bias = gtsam.imuBias.ConstantBias()
        return None

    # ------------------------------------------------------------------ keyframes

    def _stamp(self, stamps: Stamps, k: int, t_ns: int) -> None:
        t_s = self._rel_s(t_ns)
        self.kf_t_s[k] = t_s
        for key in (X(k), V(k), B(k)):
            stamps[key] = t_s

    def _reset_pim(self, t_ns: int) -> None:
        self.pim = make_pim(self.params, self.bias)
        self.pim_t_ns = t_ns

    def _refresh_estimate(self) -> None:
        self.estimate = self._live.calculateEstimate()
        k = self.kf
        self.nav = gtsam.NavState(self.estimate.atPose3(X(k)), self.estimate.atVector(V(k)))
        self.bias = self.estimate.atConstantBias(B(k))
        self.good_bias = self.bias

    def _add_keyframe(self, obs: FrameObservations) -> StateEstimate | None:
        tic = time.perf_counter()
        cfg = self.cfg
        k_prev, k = self.kf, self.kf + 1
        predicted = self.pim.predict(self.nav, self.bias)
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        stamps: Stamps = {}
        graph.add(gtsam.CombinedImuFactor(X(k_prev), V(k_prev), X(k), V(k), B(k_prev), B(k), self.pim))
        assert self.last_kf_obs is not None, "set by _start before any keyframe is added"
        still = self.stillness.add_zero_velocity(graph, k, obs, self.last_kf_obs, self.imu, self._rel_s(obs.t_ns))
        values.insert(X(k), predicted.pose())
        values.insert(V(k), predicted.velocity())
        values.insert(B(k), self.bias)
        self._stamp(stamps, k, obs.t_ns)
        self.kf = k
        # Keyframes older than this leave the window in this very update: no factor may keep them (issue 1976).
        t_cut = self.kf_t_s[k] - cfg.window.lag_s
        window = [i for i in self.kf_t_s if self.kf_t_s[i] >= t_cut + 1e-6]
        k_oldest = min(window)
        leaving = [i for i in self.kf_t_s if i < k_oldest]
        self.output.release(leaving, self.estimate)
        for i in leaving:
            del self.kf_t_s[i]
        landmarks = self.book.landmark_leaving(k_oldest, self.estimate, self.kf_t_s)
        self.book.drop_keyframes_before(k_oldest)
        poses = {i: self.estimate.atPose3(X(i)).matrix() for i in window if self.estimate.exists(X(i))}
        poses[k] = predicted.pose().matrix()
        if self.belief is not None:
            obs = self._judge_motion(k, k_oldest, obs, poses)
        self.admitted_ids = obs.track_ids
        self.book.add_observations(k, obs.track_ids, obs.xy, obs.xy_right)
        # The landmarks made just now are not in the estimate yet: `landmarks.values` holds them.
        seen = self.book.extend_landmarks(k, poses[k], self.estimate, landmarks.values, self.kf_t_s[k])
        remove = _apply_edits([landmarks, seen], graph, values, stamps)
        plan = self.book.plan(poses, moving=not still)
        remove += plan.remove_indices
        still_oldest = k_oldest in self.stillness.still_after_motion
        prior_added = self.priors.add_oldest_pose(graph, k_oldest, self.estimate, remove, still_oldest)
        n_fixed = graph.size()
        for i in range(plan.graph.size()):
            graph.add(plan.graph.at(i))
        try:
            self._live.update(graph, values, stamps, remove)
        except RuntimeError as err:  # IndeterminantLinearSystemException and friends
            detail = f"{type(err).__name__}: {' '.join(str(err).split())[:120] or '(no message)'}"
            return self._reset(obs, predicted, "solver", detail)
        new_indices = list(self._live.getISAM2Result().getNewFactorsIndices())
        if prior_added:
            self.priors.oldest_added(k_oldest, int(new_indices[n_fixed - 1]))
        self.book.commit(plan, new_indices[n_fixed:])
        self._refresh_estimate()
        if self.book.no_parallax:
            self.stats.record_no_parallax(self.kf_t_s[k] - self.kf_t_s.get(k_prev, self.kf_t_s[k]))
        reason = divergence_reason(self.nav.velocity(), self.bias.gyroscope(), self.bias.accelerometer(), cfg.health)
        if reason:
            self._reinitialize(obs, reason)
            return None
        self.anchor_T_W_B = self.nav.pose().matrix()
        correction = predicted.pose().rotation().between(self.nav.pose().rotation())
        self.consistency.add(self.kf_t_s[k], float(np.degrees(np.linalg.norm(gtsam.Rot3.Logmap(correction)))))
        self.last_kf_obs = obs
        self._reset_pim(obs.t_ns)
        self.stats.record_keyframe((time.perf_counter() - tic) * 1e3, len(window), self.book.n_factors)
        return self._keyframe_estimate(k, obs.t_ns)

    def _judge_motion(
        self, k: int, k_oldest: int, obs: FrameObservations, T_W_B: dict[int, np.ndarray]
    ) -> FrameObservations:
        """Test every track keyframe `k` saw at the window's poses `T_W_B`, fold the tests and the gates'
        rejections into the beliefs, evict the tracks whose geometry now moves (one that only came to look moving
        keeps the factor it has and gets no more observations, as under the appearance filter) and give the ones
        that just earned their place their window history; returns the observations the smoother uses."""
        assert self.belief is not None, "only with motion evidence"
        test, belief = self.motion_test, self.belief
        test.add(k, obs.track_ids, obs.xy)
        test.drop_before(k_oldest)
        belief.update(*test.score(T_W_B, obs.track_ids))
        rejected = self.book.pop_rejected()
        belief.penalise(list(rejected), list(rejected.values()))
        keep, entered, left = belief.admit(obs.track_ids, obs.class_probs)
        for tid in left:
            if belief.evidence.get(tid, 0.0) < 0.0:  # its geometry moves: what it said so far goes too
                self.book.evict(tid)
        for tid in entered:
            for k_seen, xy in test.history(tid).items():
                if k_seen < k:
                    self.book.add_observations(k_seen, np.array([tid]), xy[None])
        belief.forget_except(set(test.obs))
        return obs.subset(keep)

    # ------------------------------------------------------------------ outputs

    def _keyframe_estimate(self, k: int, t_ns: int) -> StateEstimate:
        self.output.publish(k, t_ns)
        return window_estimate(self.estimate, k, t_ns)

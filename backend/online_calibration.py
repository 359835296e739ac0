"""Online camera-IMU calibration: the time offset and the extrinsic rotation, estimated while the run goes on.

What makes both observable is the rotation. Vision measures the camera's rotation between two frames a short
span apart (`backend/two_view_rotation.py`, points only); the gyro measures the body's. They agree only at the
right offset `t_imu = t_cam + tau` (a wrong one compares two different stretches of a changing angular velocity:
the error is the change of the angular velocity over the span times the offset error) and at the right extrinsic
rotation (a wrong one turns the camera's rotation axis away from the gyro's). The gyro bias is estimated with them,
constant over the window.

Gauss-Newton over the pairs of the last `window_s`, with priors: the calibration's offset (Kalibr's value, or 0)
with `time_offset_sigma_s`, no extrinsic correction with `extrinsic_rotation_sigma_deg`. Where the motion does not
excite them (a standing start, a straight constant turn) the data do not move them and the prior holds; the
posterior sigma says how well each is known.

Why beside the smoother, not inside it: GTSAM's smart factors take a fixed `body_P_sensor`, so an offset or
extrinsic state inside the graph needs a camera-pose variable per keyframe tied to the body's by a custom factor,
and every factor path changes. The rotation pairs carry the information that matters for both (VINS-Mono
calibrates its extrinsic rotation from the same pairs), and the smoother gets the estimate by its frames' stamps
(`t_cam + tau`) and its observations' bearings (rotated by the correction).
"""

from __future__ import annotations

import logging
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.backend.config import CalibrationConfig
from mdvio.backend.report import CalibrationReport, CalibrationSample
from mdvio.backend.two_view_rotation import relative_rotation
from mdvio.types import ImuBatch

log = logging.getLogger(__name__)

_GN_ITERATIONS = 15  # from a prior far off (30 ms) the Huber weights need a dozen; a warm start needs 2-3
_HUBER = 2.0  # whitened units
_DROP_SIGMAS = 6.0  # a pair this far off (a frame of movers, a track set swap) is left out of the solve
_STEP_S = 1e-4  # numeric derivative steps: offset (s), rotation (rad), bias (rad/s)
_STEP_ROT = 1e-5
_CONVERGED_S = 1e-5  # a hundredth of a millisecond
_CONVERGED_ROT = 2e-6  # rad (and rad/s of bias): a ten-thousandth of a degree


@dataclass(frozen=True)
class CalibrationEstimate:
    """The estimate after one solve: the offset `t_imu = t_cam + time_offset_s`, the extrinsic correction
    `R_B_C = R_B_C(calibration) @ Exp(rotation_correction)` (rotation vector, camera frame, rad), the gyro bias and
    their sigmas, from `n_pairs` rotation pairs."""

    t_s: float
    time_offset_s: float
    time_offset_sigma_s: float
    rotation_correction: np.ndarray
    rotation_sigma: np.ndarray
    bias_gyro: np.ndarray
    n_pairs: int


def _moving_average(x: np.ndarray, t: np.ndarray, width_s: float) -> np.ndarray:
    """`x (N, 3)` averaged over a centred window of about `width_s` (fewer samples at the ends; a symmetric
    window shifts nothing in time)."""
    if len(t) < 2 or width_s <= 0:
        return x
    half = int(round(width_s / float(np.median(np.diff(t))) / 2))
    if half < 1:
        return x
    kernel = np.ones(2 * half + 1)
    counts = np.convolve(np.ones(len(x)), kernel, mode="same")
    return np.stack([np.convolve(x[:, i], kernel, mode="same") / counts for i in range(3)], axis=1)


class GyroIntegral:
    """The gyro's orientation integrated from the first sample (zero bias), and what the bias Jacobian needs, at
    arbitrary times.

    The angular velocity is linear between samples. Holding each sample until the next (as the preintegration
    does) delays the integral by half a sample period, 2.5 ms at 200 Hz: a bias of the offset estimate as large
    as what it must resolve. The samples are smoothed by a centred moving average over `smoothing_s` first: the
    offset's information must come from how the motion's angular velocity changes, not from the sample noise,
    whose differences would otherwise read as a (random) offset even for a camera standing still."""

    def __init__(self, imu: ImuBatch, smoothing_s: float = 0.0, slow_s: float = 0.2) -> None:
        self.t = imu.t_ns.astype(np.float64) * 1e-9
        self.gyro = _moving_average(np.asarray(imu.gyro, float), self.t, smoothing_s)
        self.slow = _moving_average(np.asarray(imu.gyro, float), self.t, slow_s)  # for the excitation test
        self.slow_s = slow_s
        dt = np.diff(self.t)
        self.dt = np.r_[dt, dt[-1]] if len(dt) else np.ones(1)
        steps = Rotation.from_rotvec(0.5 * (self.gyro[:-1] + self.gyro[1:]) * dt[:, None]).as_matrix()
        R = np.empty((len(self.t), 3, 3))
        R[0] = np.eye(3)
        for i, step in enumerate(steps):
            R[i + 1] = R[i] @ step
        self.R = R
        # S[i] = sum over samples j < i of R(t_{j+1}) dt_j: the bias Jacobian of a span is a difference of it
        self.S = np.concatenate([np.zeros((1, 3, 3)), np.cumsum(R[1:] * dt[:, None, None], axis=0)])

    def _index(self, t_s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.t, t_s, side="right") - 1, 0, len(self.t) - 2)

    def orientation(self, t_s: np.ndarray) -> np.ndarray:
        """`(N, 3, 3)` orientation at times `t_s (N,)` (s, IMU clock)."""
        i = self._index(t_s)
        u = (t_s - self.t[i])[:, None]
        slope = (self.gyro[i + 1] - self.gyro[i]) / self.dt[i][:, None]
        return self.R[i] @ Rotation.from_rotvec(self.gyro[i] * u + 0.5 * slope * u**2).as_matrix()

    def span(self, ta: np.ndarray, tb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Over `[ta, tb]`: `R_Ba_Bb (N, 3, 3)` at zero bias and its bias Jacobian `J (N, 3, 3)` (right
        perturbation: at bias b the rotation is `R_Ba_Bb Exp(-J b)`)."""
        Ra, Rb = self.orientation(ta), self.orientation(tb)
        ia, ib = self._index(ta), self._index(tb)
        span_sum = (
            self.S[ib] - self.S[ia]
            + self.R[ib + 1] * (tb - self.t[ib])[:, None, None]
            - self.R[ia + 1] * (ta - self.t[ia])[:, None, None]
        )  # fmt: skip
        return np.swapaxes(Ra, 1, 2) @ Rb, np.swapaxes(Rb, 1, 2) @ span_sum

    @staticmethod
    def at_bias(span: tuple[np.ndarray, np.ndarray], bias: np.ndarray) -> np.ndarray:
        """A `span`'s rotations at gyro bias `bias`, to first order in the bias."""
        R0, J = span
        return R0 @ Rotation.from_rotvec(-(J @ bias)).as_matrix()

    def relative(self, ta: np.ndarray, tb: np.ndarray, bias: np.ndarray) -> np.ndarray:
        """`R_Ba_Bb (N, 3, 3)` over `[ta, tb]` at gyro bias `bias`, to first order in the bias."""
        return self.at_bias(self.span(ta, tb), bias)

    def slow_rate(self, t_s: np.ndarray) -> np.ndarray:
        """`(N, 3)` angular velocity averaged over `slow_s` around `t_s`, rad/s."""
        return self.slow[np.clip(np.searchsorted(self.t, t_s), 0, len(self.t) - 1)]

    def slow_rate_noise(self, density: float) -> float:
        """The white noise of `slow_rate` (rad/s) for a gyro of noise `density` (rad/s/sqrt(Hz))."""
        return density / np.sqrt(self.slow_s)

    @property
    def end_s(self) -> float:
        """The last sample's time."""
        return float(self.t[-1])


@dataclass
class _Pair:
    ta: float  # camera clock, s
    tb: float
    R_b_a: np.ndarray  # vision: x_b ~ R_b_a x_a
    W: np.ndarray  # 3x3 whitening of the rotation residual (vision and gyro noise)
    tau_then: float  # the offset the frames were stamped with when tracked


class OnlineCalibration:
    """Feed each frame's tracks with `add_frame`; read `estimate` (None until the first solve)."""

    def __init__(
        self,
        cfg: CalibrationConfig,
        imu: ImuBatch,
        R_B_C: np.ndarray,
        focal_px: float,
        gyro_noise_density: float,
        prior_time_offset_s: float,
    ) -> None:
        self.cfg = cfg
        self.gyro = GyroIntegral(imu, cfg.gyro_smoothing_s, cfg.pair_span_s) if len(imu) >= 2 else None
        self.R_B_C = np.asarray(R_B_C, float)
        self.sigma = cfg.point_sigma_px / focal_px
        self.gyro_density = gyro_noise_density
        self.prior_tau = prior_time_offset_s
        self.frames: deque[tuple[float, np.ndarray, np.ndarray]] = deque()  # (t_cam_s, ids, xy)
        self.pairs: deque[_Pair] = deque()
        self.n_frames = 0
        self.t0_s: float | None = None  # the first frame's camera time: the report's times count from it
        self.last_solve_s = -np.inf
        self.excited_share = 0.0  # of the last solve's pairs, those whose angular velocity changed enough
        self.params = self._prior_mean()
        self.applied = self._prior_mean()  # what the smoother gets: the estimates the data determine
        self.offset_applied = False
        self.rotation_applied = False
        self.hold_over = False
        self.estimate: CalibrationEstimate | None = None
        self.history: list[CalibrationEstimate] = []

    # ------------------------------------------------------------------ parameters
    # p = [tau, rotation correction (3, only with extrinsics on), gyro bias (3)]

    @property
    def _n_rot(self) -> int:
        return 3 if self.cfg.extrinsic_rotation else 0

    def _prior_mean(self) -> np.ndarray:
        return np.r_[self.prior_tau, np.zeros(self._n_rot), np.zeros(3)]

    def _prior_sigmas(self) -> np.ndarray:
        rot = np.full(self._n_rot, np.radians(self.cfg.extrinsic_rotation_sigma_deg))
        return np.r_[self.cfg.time_offset_sigma_s, rot, np.full(3, self.cfg.bias_sigma)]

    def _unpack(self, p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        n = self._n_rot
        return float(p[0]), (p[1 : 1 + n] if n else np.zeros(3)), p[1 + n : 4 + n]

    def time_offset_s(self) -> float:
        """The offset to stamp frames with now: the calibration's until the data determine it."""
        return float(self.applied[0])

    def rotation_correction(self) -> np.ndarray:
        """`Exp(correction)` turns a bearing of the true camera into the calibrated camera's: `R_B_C(cal) @ f'`
        with `f' = Exp(c) f` is the body direction of `f`. Identity while extrinsics are off."""
        return Rotation.from_rotvec(self._unpack(self.applied)[1]).as_matrix()

    def holding(self, t_cam_s: float) -> bool:
        """Whether the smoother should wait for the first estimates: the offset or the rotation is estimated and
        still has none applied, and the first frame is less than `hold_s` ago."""
        waiting = (self.cfg.time_offset and not self.offset_applied) or (
            self.cfg.extrinsic_rotation and not self.rotation_applied
        )
        if not waiting or self.t0_s is None:
            return False
        self.hold_over = self.hold_over or t_cam_s - self.t0_s >= self.cfg.hold_s
        return not self.hold_over

    def stop_holding(self) -> None:
        """No more waiting (the sequence ended)."""
        self.hold_over = True

    def corrected_bearings(self, xy: np.ndarray) -> np.ndarray:
        """Normalised points `xy (N, 2)` of the true camera as the calibrated camera's (unchanged while
        extrinsics are off)."""
        if not self.cfg.extrinsic_rotation or len(xy) == 0:
            return xy
        f = np.column_stack([xy, np.ones(len(xy))]) @ self.rotation_correction().T
        return f[:, :2] / f[:, 2:3]

    # ------------------------------------------------------------------ data

    def add_frame(self, t_cam_s: float, track_ids: np.ndarray, xy: np.ndarray) -> None:
        """One frame's tracks on the camera clock (ids, undistorted normalised `xy (N, 2)`)."""
        if self.gyro is None:
            return
        self.n_frames += 1
        if self.t0_s is None:
            self.t0_s = t_cam_s
        self.frames.append((t_cam_s, np.asarray(track_ids), np.asarray(xy, float)))
        while len(self.frames) > 2 and self.frames[1][0] <= t_cam_s - self.cfg.pair_span_s:
            self.frames.popleft()
        if self.n_frames % self.cfg.pair_every_frames == 0 and t_cam_s - self.frames[0][0] >= self.cfg.pair_span_s:
            self._add_pair(self.frames[0], self.frames[-1])
        while self.pairs and self.pairs[0].tb < t_cam_s - self.cfg.window_s:
            self.pairs.popleft()
        if t_cam_s - self.last_solve_s >= self.cfg.solve_every_s and len(self.pairs) >= self.cfg.min_pairs:
            self.last_solve_s = t_cam_s
            self._solve(t_cam_s)

    def _add_pair(self, a: tuple[float, np.ndarray, np.ndarray], b: tuple[float, np.ndarray, np.ndarray]) -> None:
        assert self.gyro is not None
        (ta, ids_a, xy_a), (tb, ids_b, xy_b) = a, b
        _, ia, ib = np.intersect1d(ids_a, ids_b, assume_unique=True, return_indices=True)
        if len(ia) < self.cfg.min_points:
            return
        if len(ia) > self.cfg.max_points:  # evenly over the track ids: the pair's cost stays bounded
            pick = np.linspace(0, len(ia) - 1, self.cfg.max_points).round().astype(int)
            ia, ib = ia[pick], ib[pick]
        tau, corr, bias = self._unpack(self.params)
        if tb + tau > self.gyro.end_s or ta + tau < self.gyro.t[0]:
            return
        R_C = self.R_B_C @ Rotation.from_rotvec(corr).as_matrix()
        R_Ba_Bb = self.gyro.relative(np.array([ta + tau]), np.array([tb + tau]), bias)[0]
        R_init = (R_C.T @ R_Ba_Bb @ R_C).T
        vis = relative_rotation(xy_a[ia], xy_b[ib], R_init, self.sigma)
        if vis is None:
            return
        gyro_var = self.gyro_density**2 * (tb - ta)
        cov = vis.cov + gyro_var * np.eye(3)
        W = np.linalg.cholesky(np.linalg.inv(cov)).T  # W^T W = cov^-1
        self.pairs.append(_Pair(ta, tb, vis.R_1_0, W, float(self.applied[0])))

    # ------------------------------------------------------------------ solve

    def _residuals(self, p: np.ndarray, span: tuple[np.ndarray, np.ndarray], R_b_a: np.ndarray, W: np.ndarray):
        """The whitened rotation residuals at parameters `p`, the gyro `span`s integrated at `p`'s offset."""
        _, corr, bias = self._unpack(p)
        R_C = self.R_B_C @ Rotation.from_rotvec(corr).as_matrix()
        R_Ca_Cb = R_C.T @ GyroIntegral.at_bias(span, bias) @ R_C
        r = Rotation.from_matrix(R_b_a @ R_Ca_Cb).as_rotvec()
        return np.einsum("nij,nj->ni", W, r)

    def _solve(self, t_s: float) -> None:
        # The frontend tracked the frames with the gyro's rotation at the offset it had then (KLT's prediction,
        # the two-view RANSAC): tracks kept under an offset far from today's agree with that offset's rotation
        # more than with the truth, and pull the estimate back to it. Those pairs leave once enough newer ones exist.
        now = float(self.applied[0])
        fresh = [q for q in self.pairs if abs(q.tau_then - now) <= self.cfg.stale_offset_s]
        pairs = fresh if len(fresh) >= self.cfg.min_pairs else list(self.pairs)
        ta = np.array([q.ta for q in pairs])
        tb = np.array([q.tb for q in pairs])
        R_b_a = np.stack([q.R_b_a for q in pairs])
        W = np.stack([q.W for q in pairs])
        mean, sig = self._prior_mean(), self._prior_sigmas()
        # the offset is a parameter only when estimated; otherwise it stays the calibration's
        free = np.flatnonzero(np.r_[self.cfg.time_offset, np.ones(len(mean) - 1, bool)])
        steps = np.r_[_STEP_S, np.full(len(mean) - 1, _STEP_ROT)][free]
        p = self.params.copy()
        keep = np.ones(len(ta), bool)
        # the offset shows only where the angular velocity changes across a pair: below the gyro's own noise
        # floor that change is noise and would read as a (random) offset, so those pairs say nothing about it
        assert self.gyro is not None
        tau = p[0]
        change = np.linalg.norm(self.gyro.slow_rate(tb + tau) - self.gyro.slow_rate(ta + tau), axis=1)
        floor = np.sqrt(2.0) * self.gyro.slow_rate_noise(self.gyro_density)
        excited = change > self.cfg.excitation_sigmas * floor
        self.excited_share = float(excited.mean())
        prior_info = np.diag(sig[free] ** -2)
        H = prior_info
        for _ in range(_GN_ITERATIONS):
            # the gyro is integrated once per offset: only the offset's derivative needs a second integration
            span = self.gyro.span(ta + p[0], tb + p[0])
            r = self._residuals(p, span, R_b_a, W)
            norm = np.linalg.norm(r, axis=1)
            keep = norm < _DROP_SIGMAS * max(1.0, float(np.median(norm)))
            w = np.where(norm <= _HUBER, 1.0, _HUBER / np.maximum(norm, 1e-12)) * keep
            columns = []
            for h, i in zip(steps, free, strict=True):
                moved = p + h * np.eye(len(p))[i]
                moved_span = self.gyro.span(ta + moved[0], tb + moved[0]) if i == 0 else span
                columns.append((self._residuals(moved, moved_span, R_b_a, W) - r) / h)
            J = np.stack(columns, axis=-1)  # (pairs, 3, free parameters)
            if self.cfg.time_offset:
                J[~excited, :, 0] = 0.0
            Jf, rf, wf = J.reshape(-1, len(free)), r.reshape(-1), np.repeat(w, 3)
            H = Jf.T @ (wf[:, None] * Jf) + prior_info
            g = Jf.T @ (wf * rf) + (p - mean)[free] / sig[free] ** 2
            step = np.zeros(len(p))
            step[free] = -np.linalg.solve(H, g)
            p = p + step
            if abs(step[0]) < _CONVERGED_S and np.linalg.norm(step[1:]) < _CONVERGED_ROT:
                break
        cov = np.zeros((len(p), len(p)))
        cov[np.ix_(free, free)] = np.linalg.inv(H)
        self.params = p
        tau, corr, bias = self._unpack(p)
        n = self._n_rot
        rot_sigma = np.sqrt(np.diag(cov)[1 : 1 + n]) if n else np.zeros(3)
        # a weakly determined estimate wanders within its prior (a standing camera): the smoother keeps the
        # calibration until the estimate is known well
        if self.cfg.time_offset and np.sqrt(cov[0, 0]) < self.cfg.apply_time_offset_sigma_s:
            self.applied[0] = tau
            self.offset_applied = True
        if n and np.all(rot_sigma < np.radians(self.cfg.apply_rotation_sigma_deg)):
            self.applied[1 : 1 + n] = corr
            self.rotation_applied = True
        assert self.t0_s is not None  # set by the first frame
        self.estimate = CalibrationEstimate(
            round(t_s - self.t0_s, 3),
            tau,
            float(np.sqrt(cov[0, 0])),
            corr.copy(),
            rot_sigma,
            bias.copy(),
            int(keep.sum()),
        )
        self.history.append(self.estimate)

    # ------------------------------------------------------------------ report

    def T_B_C(self, T_B_C: np.ndarray) -> np.ndarray:
        """The calibration's `T_B_C` with the estimated rotation correction."""
        out = np.array(T_B_C, float)
        out[:3, :3] = out[:3, :3] @ self.rotation_correction()
        return out

    def beyond_prior(self) -> list[str]:
        """The estimates that contradict the calibration, by name: determined (handed to the smoother), more than
        3 of their own sigmas from the calibration's value, and by more than `wrong_offset_s` /
        `wrong_rotation_deg` (the sigmas are a few times too small: on right calibrations the offset's error is
        0.2-0.5 ms at a sigma of 0.1).

        Not 3 sigmas of the prior: that would miss every error smaller than three prior widths (a 20 ms prior
        would let a 50 ms offset pass)."""
        est = self.estimate
        if est is None:
            return []
        out = []
        moved_s = abs(est.time_offset_s - self.prior_tau)
        tau_applied = self.cfg.time_offset and self.applied[0] == est.time_offset_s
        if tau_applied and moved_s > max(3 * est.time_offset_sigma_s, self.cfg.wrong_offset_s):
            out.append("time_offset")
        n = self._n_rot
        rotation_applied = n and np.array_equal(self.applied[1 : 1 + n], est.rotation_correction)
        bound = np.maximum(3 * est.rotation_sigma, np.radians(self.cfg.wrong_rotation_deg))
        if rotation_applied and np.any(np.abs(est.rotation_correction) > bound):
            out.append("extrinsic_rotation")
        return out

    def report(self, T_B_C: np.ndarray) -> CalibrationReport:
        """The report's section: the final estimate (the calibration's while none was made) and its history."""
        est = self.estimate
        deg = [round(float(v), 4) for v in np.degrees(est.rotation_correction)] if est else [0.0, 0.0, 0.0]
        return CalibrationReport(
            time_offset_estimated=self.cfg.time_offset,
            extrinsic_rotation_estimated=self.cfg.extrinsic_rotation,
            prior_time_offset_s=self.prior_tau,
            time_offset_s=round(est.time_offset_s if est else self.prior_tau, 6),
            time_offset_sigma_s=round(est.time_offset_sigma_s if est else self.cfg.time_offset_sigma_s, 6),
            rotation_correction_deg=deg,
            rotation_sigma_deg=[round(float(v), 4) for v in np.degrees(est.rotation_sigma)] if est else [0.0] * 3,
            T_B_C=[[round(float(v), 9) for v in row] for row in self.T_B_C(T_B_C)],
            rotation_pairs=est.n_pairs if est else 0,
            excited_share=round(self.excited_share, 3),
            beyond_prior=self.beyond_prior(),
            history=[
                CalibrationSample(
                    e.t_s,
                    round(e.time_offset_s, 6),
                    round(e.time_offset_sigma_s, 6),
                    [round(float(v), 4) for v in np.degrees(e.rotation_correction)],
                )
                for e in self.history
            ],
        )

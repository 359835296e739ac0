"""Smooth closed-form body trajectories (hand-held, car-like, MAV-like) around the synthetic city block.

Every quantity is analytic, so velocity, acceleration and angular velocity are exact derivatives of the pose:
the simulated IMU agrees with the ground truth to rounding error.

Construction (all in "path time" sigma, then composed with a time warp sigma(t) for a static start):
- the path follows the street ring, an ellipse `C(theta) = (a cos theta, b sin theta)` with
  `theta(sigma) = theta0 + omega_lap sigma + sines(sigma)`, plus small world-axis offsets (sums of sines);
- the vehicle frame V (x forward, y left, z up) has Euler angles yaw = heading of the ellipse tangent + sines,
  pitch = sines, roll = sines (`R_W_V = Rz(yaw) Ry(pitch) Rx(roll)`);
- the body (IMU) frame is mounted as EuRoC's: body x up, body z forward, so that EuRoC's `T_B_C` looks ahead.
With `loop=True` every sine is an integer harmonic of the lap and the ellipse is traversed exactly once, so the
end pose equals the start pose.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from mdvio.errors import MdvioError

# The street ring's centre line (metres); datasets/synthetic/world.py builds the block around it.
RING_SEMI_AXIS_X = 30.0
RING_SEMI_AXIS_Y = 18.0
RING_MEAN_RADIUS = float(np.sqrt((RING_SEMI_AXIS_X**2 + RING_SEMI_AXIS_Y**2) / 2.0))
STATIC_START_RAMP_S = 1.0  # how long the body takes to go from rest to its path speed

# EuRoC-like mount: body x up, body y right, body z forward (columns: body axes in V = forward/left/up).
R_V_B_EUROC = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])

STYLES = ("handheld", "car", "mav")


@dataclass
class MotionSample:
    """The true motion at times `t_s (N,)`: `R_W_B (N,3,3)`, `p_W (N,3)`, `v_W (N,3)`, `a_W (N,3)` and the
    body angular velocity `omega_B (N,3)` (rad/s, in the body frame)."""

    t_s: np.ndarray
    R_W_B: np.ndarray
    p_W: np.ndarray
    v_W: np.ndarray
    a_W: np.ndarray
    omega_B: np.ndarray

    def T_W_B(self) -> np.ndarray:
        """The poses as `(N, 4, 4)` homogeneous transforms."""
        T = np.tile(np.eye(4), (len(self.t_s), 1, 1))
        T[:, :3, :3] = self.R_W_B
        T[:, :3, 3] = self.p_W
        return T


class BodyTrajectory(Protocol):
    """What the renderer and the IMU simulator need of a trajectory (`Trajectory`, `hard_motion`'s)."""

    duration_s: float

    def sample(self, t_s: np.ndarray) -> MotionSample:
        """The motion at times `t_s (N,)` seconds."""
        ...

    def T_W_B(self, t_s: float) -> np.ndarray:
        """The body pose at one time, 4x4."""
        ...


@dataclass(frozen=True)
class Sines:
    """`f(s) = sum_k A_k (sin(w_k s + phi_k) - sin(phi_k))`: a smooth signal that is zero at s = 0."""

    amp: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    def eval(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Value and first two derivatives at `s (N,)`."""
        arg = np.outer(s, self.omega) + self.phase
        sin, cos = np.sin(arg), np.cos(arg)
        f = (sin - np.sin(self.phase)) @ self.amp
        df = cos @ (self.amp * self.omega)
        ddf = -sin @ (self.amp * self.omega**2)
        return f, df, ddf


def smoothstep(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quintic smoothstep `S(u)` on `u` clipped to [0, 1], its integral from 0 to the clipped `u`, and its
    derivative."""
    c = np.clip(u, 0.0, 1.0)
    return 10 * c**3 - 15 * c**4 + 6 * c**5, 2.5 * c**4 - 3 * c**5 + c**6, 30 * c**2 * (1 - c) ** 2


@dataclass(frozen=True)
class TimeWarp:
    """Path time `sigma(t)`: 0 until `t_start`, then a quintic-smoothstep speed-up to `d sigma/dt = 1`
    over `ramp_s`, so the motion starts from rest with continuous acceleration.

    `stops` ((start s, still s) pairs, in sequence time, after the static start) halt the motion mid-run: the rate
    falls to 0 over `ramp_s` from `start`, stays 0 for `still` seconds and rises back over `ramp_s` (a car at a
    light, a drone hovering); they are applied before the static start's warp."""

    t_start: float
    ramp_s: float
    stops: tuple[tuple[float, float], ...] = ()

    def eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`sigma, d sigma/dt, d^2 sigma/dt^2` at `t (N,)`."""
        s, ds, dds = self._stopped(t)
        if self.t_start <= 0.0:
            return s, ds, dds
        rate, integral, d_rate = smoothstep((s - self.t_start) / self.ramp_s)
        ramp_part = self.ramp_s * integral
        after = np.maximum(s - self.t_start - self.ramp_s, 0.0)
        # chain rule: sigma(s(t)); without stops s = t and these are the static start's own values
        return ramp_part + after, rate * ds, d_rate / self.ramp_s * ds**2 + rate * dds

    def path_span(self, duration_s: float) -> float:
        """`sigma(duration_s)`: how much path time the sequence covers."""
        return float(self.eval(np.array([duration_s]))[0][0])

    def _stopped(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The time warp of the stops alone: `t` minus the time spent stopping, and its two derivatives."""
        t = t.astype(float)
        s, ds, dds = t.copy(), np.ones_like(t), np.zeros_like(t)
        r = self.ramp_s
        for start, still in self.stops:  # each stop: rate 1 - (S(u1) - S(u2))
            u1, u2 = (t - start) / r, (t - start - r - still) / r
            (S1, I1, dS1), (S2, I2, dS2) = smoothstep(u1), smoothstep(u2)
            s -= r * (I1 + np.maximum(u1 - 1.0, 0.0) - I2 - np.maximum(u2 - 1.0, 0.0))
            ds -= S1 - S2
            dds -= (dS1 - dS2) / r
        return s, ds, dds


@dataclass(frozen=True)
class _StyleParams:
    """Motion character of one style: nominal speed, height, and sine ranges (amplitude caps in m or rad)."""

    speed_mps: float
    height_m: float
    accel_target: float  # m/s^2 per offset term
    offset_cap: tuple[float, float, float]  # x, y, z amplitude caps, m
    offset_omega: tuple[float, float]  # rad/s
    along_accel: float  # m/s^2 of along-track speed variation
    angle_rate_target: float  # rad/s per angle term
    angle_cap: tuple[float, float, float]  # yaw, pitch, roll, rad
    angle_omega: tuple[float, float]  # rad/s


_STYLE_PARAMS = {
    "handheld": _StyleParams(1.3, 1.6, 0.8, (0.35, 0.35, 0.12), (1.5, 6.0), 0.4, 0.5, (0.40, 0.20, 0.15), (0.8, 4.0)),
    "mav": _StyleParams(1.6, 2.2, 1.2, (0.9, 0.9, 0.5), (0.8, 4.0), 0.6, 0.5, (0.5, 0.12, 0.12), (0.6, 3.0)),
    "car": _StyleParams(5.0, 1.5, 0.4, (0.25, 0.25, 0.02), (0.5, 3.0), 0.8, 0.05, (0.03, 0.02, 0.02), (1.0, 5.0)),
}
_TERMS = 3  # sines per channel


def euler_zyx_matrix(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """`Rz(yaw) @ Ry(pitch) @ Rx(roll)` for `(N,)` angles -> `(N, 3, 3)`."""
    cy, sy, cp, sp, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    R = np.empty((len(yaw), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sp, cp * sr, cp * cr
    return R


def euler_zyx_body_rate(pitch, roll, d_yaw, d_pitch, d_roll) -> np.ndarray:
    """Body angular velocity of `Rz Ry Rx` from the Euler-angle rates -> `(N, 3)`."""
    cp, sp, cr, sr = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    wx = d_roll - sp * d_yaw
    wy = cr * d_pitch + sr * cp * d_yaw
    wz = -sr * d_pitch + cr * cp * d_yaw
    return np.stack([wx, wy, wz], axis=1)


class Trajectory:
    """A body trajectory `T_W_B(t)`, `t` in seconds from the sequence start, defined for `0 <= t <= duration_s`."""

    def __init__(
        self,
        duration_s: float,
        theta0: float,
        omega_lap: float,
        theta_sines: Sines,
        offset_sines: tuple[Sines, Sines, Sines],
        angle_sines: tuple[Sines, Sines, Sines],
        height_m: float,
        warp: TimeWarp,
        R_V_B: np.ndarray = R_V_B_EUROC,
    ) -> None:
        self.duration_s = float(duration_s)
        self._theta0, self._omega_lap, self._theta_sines = theta0, omega_lap, theta_sines
        self._offset_sines, self._angle_sines = offset_sines, angle_sines
        self._height_m, self._warp, self._R_V_B = height_m, warp, np.asarray(R_V_B, dtype=float)

    def sample(self, t_s: np.ndarray) -> MotionSample:
        """The motion at times `t_s (N,)` seconds."""
        t_s = np.atleast_1d(np.asarray(t_s, dtype=float))
        sigma, d_sigma, dd_sigma = self._warp.eval(t_s)
        p, dp, ddp, yaw, pitch, roll, d_angles = self._path(sigma)
        # Chain rule through the time warp.
        v_W = dp * d_sigma[:, None]
        a_W = ddp * d_sigma[:, None] ** 2 + dp * dd_sigma[:, None]
        d_yaw, d_pitch, d_roll = (d * d_sigma for d in d_angles)
        R_W_V = euler_zyx_matrix(yaw, pitch, roll)
        omega_V = euler_zyx_body_rate(pitch, roll, d_yaw, d_pitch, d_roll)
        R_W_B = R_W_V @ self._R_V_B
        omega_B = omega_V @ self._R_V_B  # R_V_B^T omega_V, row-wise
        return MotionSample(t_s, R_W_B, p, v_W, a_W, omega_B)

    def T_W_B(self, t_s: float) -> np.ndarray:
        """The body pose at one time, 4x4."""
        return self.sample(np.array([t_s])).T_W_B()[0]

    def _path(self, sigma: np.ndarray):
        """Position (and its sigma-derivatives) and Euler angles (and their sigma-derivatives) at path time."""
        a, b = RING_SEMI_AXIS_X, RING_SEMI_AXIS_Y
        th_s, dth_s, ddth_s = self._theta_sines.eval(sigma)
        theta = self._theta0 + self._omega_lap * sigma + th_s
        d_theta = self._omega_lap + dth_s
        dd_theta = ddth_s
        c, s = np.cos(theta), np.sin(theta)
        curve = np.stack([a * c, b * s, np.full_like(c, self._height_m)], axis=1)
        d_curve = np.stack([-a * s, b * c, np.zeros_like(c)], axis=1)  # d/dtheta
        dd_curve = np.stack([-a * c, -b * s, np.zeros_like(c)], axis=1)
        offsets = [sines.eval(sigma) for sines in self._offset_sines]
        p = curve + np.stack([o[0] for o in offsets], axis=1)
        dp = d_curve * d_theta[:, None] + np.stack([o[1] for o in offsets], axis=1)
        ddp = dd_curve * d_theta[:, None] ** 2 + d_curve * dd_theta[:, None] + np.stack([o[2] for o in offsets], 1)
        heading = np.arctan2(b * c, -a * s)
        d_heading = a * b / (a**2 * s**2 + b**2 * c**2) * d_theta  # curvature formula of the ellipse tangent
        (yaw_s, d_yaw_s, _), (pitch, d_pitch, _), (roll, d_roll, _) = (sn.eval(sigma) for sn in self._angle_sines)
        return p, dp, ddp, heading + yaw_s, pitch, roll, (d_heading + d_yaw_s, d_pitch, d_roll)


def _draw_omegas(rng: np.random.Generator, lo: float, hi: float, lap_s: float | None) -> np.ndarray:
    """`_TERMS` angular frequencies in [lo, hi]; integer harmonics of `2 pi / lap_s` when looping."""
    if lap_s is None:
        return rng.uniform(lo, hi, _TERMS)
    base = 2.0 * np.pi / lap_s
    k_lo = max(1, int(np.ceil(lo / base)))
    k_hi = max(k_lo, int(np.floor(hi / base)))
    return base * rng.integers(k_lo, k_hi + 1, _TERMS).astype(float)


def draw_sines(
    rng: np.random.Generator, omega_range: tuple[float, float], target: float, power: int, cap: float, lap_s
) -> Sines:
    """Sines whose `power`-th derivative has amplitude `target` per term, each amplitude capped at `cap`."""
    omega = _draw_omegas(rng, *omega_range, lap_s)
    amp = np.minimum(target / omega**power, cap) * rng.uniform(0.6, 1.0, _TERMS) * rng.choice([-1.0, 1.0], _TERMS)
    return Sines(amp, omega, rng.uniform(0.0, 2.0 * np.pi, _TERMS))


def make_trajectory(
    style: str,
    duration_s: float,
    seed: int,
    loop: bool = False,
    static_start_s: float = 0.0,
    R_V_B: np.ndarray = R_V_B_EUROC,
    stops: tuple[tuple[float, float], ...] = (),
) -> Trajectory:
    """A seeded smooth trajectory along the street ring.

    Args:
        style: "handheld", "car" (planar with yaw, gentle pitch/roll) or "mav".
        duration_s: sequence length in seconds.
        seed: the same seed gives the same trajectory.
        loop: traverse the ring exactly once, ending at the start pose.
        static_start_s: hold the body still this long at the start (for static initialization).
        R_V_B: body orientation in the vehicle frame (x forward, y left, z up); EuRoC's mount by default.
        stops: (start s, still s) pairs: the body halts mid-run (`TimeWarp`).
    """
    if style not in STYLES:
        raise MdvioError(f"motion style {style!r} is not one of {', '.join(STYLES)}")
    if duration_s <= 0 or static_start_s < 0:
        raise MdvioError(f"duration ({duration_s} s) must be > 0 and static start ({static_start_s} s) >= 0")
    par = _STYLE_PARAMS[style]
    rng = np.random.default_rng([seed, STYLES.index(style)])
    warp = TimeWarp(static_start_s, STATIC_START_RAMP_S, tuple(stops))
    lap_s = warp.path_span(duration_s) if loop else None
    if lap_s is not None and lap_s < 1.0:
        raise MdvioError(f"a loop needs at least 1 s of motion after the static start; got {lap_s:.2f} s")
    omega_lap = 2.0 * np.pi / lap_s if lap_s is not None else par.speed_mps / RING_MEAN_RADIUS
    theta_sines = draw_sines(rng, par.offset_omega, par.along_accel / RING_MEAN_RADIUS, 2, np.inf, lap_s)
    # Keep the ring parameter increasing: the sines may slow the body down, never reverse it.
    speed_swing = np.sum(np.abs(theta_sines.amp * theta_sines.omega))
    if speed_swing > 0.5 * omega_lap:
        theta_sines = Sines(theta_sines.amp * 0.5 * omega_lap / speed_swing, theta_sines.omega, theta_sines.phase)
    ox, oy, oz = (draw_sines(rng, par.offset_omega, par.accel_target, 2, cap, lap_s) for cap in par.offset_cap)
    yaw, pitch, roll = (draw_sines(rng, par.angle_omega, par.angle_rate_target, 1, c, lap_s) for c in par.angle_cap)
    offsets = (ox, oy, oz)
    angles = (yaw, pitch, roll)
    theta0 = float(rng.uniform(0.0, 2.0 * np.pi))
    return Trajectory(duration_s, theta0, omega_lap, theta_sines, offsets, angles, par.height_m, warp, R_V_B)

"""Hard motion for the synthetic street: a camera that only rotates about its own centre ("rotation": a robot
turning in place, a person looking around) and the same with whip pans of ~300 deg/s ("pan").

The camera centre stays fixed on the street's centre line, so the images have no parallax at all: the body (IMU)
origin moves on a small sphere around it (`p_W_B = c_W - R_W_B t_B_C`), and its velocity and acceleration follow
exactly from the angular velocity and acceleration, as every quantity here is analytic (the simulated IMU agrees
with the ground truth to rounding error, as for `motion.Trajectory`). Pan, tilt and roll are Euler angles of the
vehicle frame (`R_W_V = Rz(yaw) Ry(pitch) Rx(roll)`, body mounted as in `motion`), each a sum of sines; a whip pan
adds a quintic-smoothstep yaw step. Static starts and mid-run stops use `motion.TimeWarp`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mdvio.datasets.synthetic.motion import (
    R_V_B_EUROC,
    STATIC_START_RAMP_S,
    MotionSample,
    Sines,
    TimeWarp,
    draw_sines,
    euler_zyx_body_rate,
    euler_zyx_matrix,
    smoothstep,
)
from mdvio.datasets.synthetic.world import ring_point
from mdvio.errors import MdvioError

ROTATION_STYLES = ("rotation", "pan")
CAMERA_HEIGHT_M = 1.6
# pan / tilt / roll ranges: a few tens of degrees of pan at up to ~20 deg/s, a little tilt and roll
_YAW_OMEGA, _YAW_RATE, _YAW_CAP = (0.15, 1.5), 0.35, 0.6
_TILT_OMEGA, _TILT_RATE, _TILT_CAP = (0.3, 2.5), 0.15, 0.12
_ROLL_CAP = 0.05
_ANGLE_SINES = (
    (_YAW_OMEGA, _YAW_RATE, _YAW_CAP),
    (_TILT_OMEGA, _TILT_RATE, _TILT_CAP),
    (_TILT_OMEGA, _TILT_RATE, _ROLL_CAP),
)
# whip pans: 80 deg in 0.45 s peaks at 1.875 x 80 / 0.45 = 333 deg/s; every 8 s from 6 s, alternating ways
WHIP_ANGLE_RAD = np.radians(80.0)
WHIP_DURATION_S = 0.45
WHIP_EVERY_S = 8.0
WHIP_FIRST_S = 6.0


def euler_zyx_body_accel(pitch, roll, d_yaw, d_pitch, d_roll, dd_yaw, dd_pitch, dd_roll) -> np.ndarray:
    """Time derivative of `motion.euler_zyx_body_rate` (the body angular acceleration) -> `(N, 3)`."""
    cp, sp, cr, sr = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    ax = dd_roll - cp * d_pitch * d_yaw - sp * dd_yaw
    # d/dt of cp * d_yaw, shared by the y and z rows
    d_cp_yaw = cp * dd_yaw - sp * d_pitch * d_yaw
    ay = -sr * d_roll * d_pitch + cr * dd_pitch + cr * d_roll * cp * d_yaw + sr * d_cp_yaw
    az = -cr * d_roll * d_pitch - sr * dd_pitch - sr * d_roll * cp * d_yaw + cr * d_cp_yaw
    return np.stack([ax, ay, az], axis=1)


@dataclass(frozen=True)
class WhipPans:
    """Yaw steps of `angles[i]` rad starting at `starts[i]` s (path time), each a smoothstep over `duration_s`."""

    starts: tuple[float, ...] = ()
    angles: tuple[float, ...] = ()
    duration_s: float = WHIP_DURATION_S

    def eval(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The added yaw and its first two derivatives at path time `s (N,)`."""
        f, df, ddf = np.zeros_like(s), np.zeros_like(s), np.zeros_like(s)
        T = self.duration_s
        for start, angle in zip(self.starts, self.angles, strict=True):
            u = (s - start) / T
            S, _, dS = smoothstep(u)
            c = np.clip(u, 0.0, 1.0)
            f += angle * S
            df += angle * dS / T
            ddf += angle * (60 * c - 180 * c**2 + 120 * c**3) / T**2
        return f, df, ddf


class RotationOnlyTrajectory:
    """The body turns so that the camera (at `t_B_C` in the body) keeps its centre at `c_W`; defined for
    `0 <= t <= duration_s` (seconds from the sequence start), with `motion.Trajectory`'s interface."""

    def __init__(
        self,
        duration_s: float,
        c_W: np.ndarray,
        heading: float,
        angle_sines: tuple[Sines, Sines, Sines],
        pans: WhipPans,
        t_B_C: np.ndarray,
        warp: TimeWarp,
        R_V_B: np.ndarray = R_V_B_EUROC,
    ) -> None:
        self.duration_s = float(duration_s)
        self._c_W, self._heading = np.asarray(c_W, float), float(heading)
        self._angle_sines, self._pans = angle_sines, pans
        self._t_B_C, self._warp, self._R_V_B = np.asarray(t_B_C, float), warp, np.asarray(R_V_B, float)

    def sample(self, t_s: np.ndarray) -> MotionSample:
        """The motion at times `t_s (N,)` seconds."""
        t_s = np.atleast_1d(np.asarray(t_s, dtype=float))
        sigma, d_sigma, dd_sigma = self._warp.eval(t_s)
        (yaw, d_yaw, dd_yaw), (pitch, d_pitch, dd_pitch), (roll, d_roll, dd_roll) = (
            sn.eval(sigma) for sn in self._angle_sines
        )
        pan, d_pan, dd_pan = self._pans.eval(sigma)
        yaw, d_yaw, dd_yaw = yaw + pan + self._heading, d_yaw + d_pan, dd_yaw + dd_pan

        def timed(d, dd):  # chain rule through the time warp
            return d * d_sigma, dd * d_sigma**2 + d * dd_sigma

        (d_yaw, dd_yaw), (d_pitch, dd_pitch), (d_roll, dd_roll) = (
            timed(d_yaw, dd_yaw),
            timed(d_pitch, dd_pitch),
            timed(d_roll, dd_roll),
        )
        R_W_B = euler_zyx_matrix(yaw, pitch, roll) @ self._R_V_B
        omega_B = euler_zyx_body_rate(pitch, roll, d_yaw, d_pitch, d_roll) @ self._R_V_B
        alpha_B = euler_zyx_body_accel(pitch, roll, d_yaw, d_pitch, d_roll, dd_yaw, dd_pitch, dd_roll) @ self._R_V_B
        t = self._t_B_C
        w_x_t = np.cross(omega_B, t)
        p_W = self._c_W - R_W_B @ t
        v_W = -np.einsum("nij,nj->ni", R_W_B, w_x_t)
        a_W = -np.einsum("nij,nj->ni", R_W_B, np.cross(alpha_B, t) + np.cross(omega_B, w_x_t))
        return MotionSample(t_s, R_W_B, p_W, v_W, a_W, omega_B)

    def T_W_B(self, t_s: float) -> np.ndarray:
        """The body pose at one time, 4x4."""
        return self.sample(np.array([t_s])).T_W_B()[0]


def make_rotation_trajectory(
    style: str,
    duration_s: float,
    seed: int,
    t_B_C: np.ndarray,
    static_start_s: float = 0.0,
    stops: tuple[tuple[float, float], ...] = (),
    c_W: np.ndarray | None = None,
    R_W_B0: np.ndarray | None = None,
    amplitude: float = 1.0,
) -> RotationOnlyTrajectory:
    """A seeded rotation-only trajectory on the street ring's centre line.

    Args:
        style: "rotation" (pan, tilt and roll as smooth sines) or "pan" (the same plus whip pans).
        duration_s: sequence length in seconds.
        seed: the same seed gives the same trajectory.
        t_B_C: the camera centre in the body frame (m): the point that stays fixed.
        static_start_s: hold still this long at the start.
        stops: (start s, still s) pairs: the camera halts mid-run.
        c_W: the fixed camera centre (m, world); default a point of the street ring's centre line, 1.6 m up.
        R_W_B0: the body's orientation at zero pan, tilt and roll; default the EuRoC mount looking along the
            street. Pan is about the world's z, which must be up.
        amplitude: scales every angle (sines and whip pans): below 1 for a camera that only looks about a little.
    """
    if style not in ROTATION_STYLES:
        raise MdvioError(f"motion style {style!r} is not one of {', '.join(ROTATION_STYLES)}")
    if duration_s <= 0 or static_start_s < 0:
        raise MdvioError(f"duration ({duration_s} s) must be > 0 and static start ({static_start_s} s) >= 0")
    rng = np.random.default_rng([seed, 100 + ROTATION_STYLES.index(style)])
    yaw, pitch, roll = (draw_sines(rng, omega, rate, 1, cap, None) for omega, rate, cap in _ANGLE_SINES)
    yaw, pitch, roll = (Sines(sn.amp * amplitude, sn.omega, sn.phase) for sn in (yaw, pitch, roll))
    theta = float(rng.uniform(0.0, 2.0 * np.pi))
    centre, tangent = ring_point(theta, 0.0)
    heading, R_V_B = float(np.arctan2(tangent[1], tangent[0])), R_V_B_EUROC
    if c_W is None:
        c_W = np.array([centre[0], centre[1], CAMERA_HEIGHT_M])
    if R_W_B0 is not None:
        heading, R_V_B = 0.0, np.asarray(R_W_B0, float)
    pans = WhipPans()
    if style == "pan":
        starts = tuple(float(s) for s in np.arange(WHIP_FIRST_S, duration_s - 1.0, WHIP_EVERY_S))
        pans = WhipPans(starts, tuple(amplitude * WHIP_ANGLE_RAD * (-1.0) ** i for i in range(len(starts))))
    warp = TimeWarp(static_start_s, STATIC_START_RAMP_S, tuple(stops))
    return RotationOnlyTrajectory(duration_s, c_W, heading, (yaw, pitch, roll), pans, t_B_C, warp, R_V_B)

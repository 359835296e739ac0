"""A simulated 6-axis IMU on a synthetic trajectory: white noise and bias random walk at given densities.

Measurements are instantaneous samples at `t_k = k / rate_hz`:
`gyro_k = omega_B(t_k) + b_g,k + n_g`, `accel_k = R_W_B(t_k)^T (a_W(t_k) - g_W) + b_a,k + n_a`, with
`g_W = (0, 0, -gravity)`, `n ~ N(0, (density * sqrt(rate_hz))^2)`,
`b_{k+1} = b_k + random_walk * sqrt(dt) * N(0, 1)`.
Integrating them with a zero-order hold over `[t_k, t_k+1)` has an O(dt) discretisation error; using the mean of
samples k and k+1 over that interval (sample k+1's specific force rotated into the frame at t_k) is second-order
accurate, as tests/datasets/synthetic/test_imu_sim.py shows; the backend integrates that way
(`backend.imu_preintegration.midpoint_sample`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mdvio.calib.imu_noise import ImuNoise
from mdvio.datasets.synthetic.motion import BodyTrajectory
from mdvio.types import ImuBatch

# Spread of the constant part of the biases at t = 0 (EuRoC-like magnitudes).
INITIAL_BIAS_GYRO_STD = 0.005  # rad/s
INITIAL_BIAS_ACCEL_STD = 0.05  # m/s^2


@dataclass
class SimulatedImu:
    """The measurements and the true biases behind them, `bias_gyro (N, 3)` rad/s, `bias_accel (N, 3)` m/s^2."""

    imu: ImuBatch
    bias_gyro: np.ndarray
    bias_accel: np.ndarray


def imu_sample_times_ns(duration_s: float, rate_hz: float, t0_ns: int = 0) -> np.ndarray:
    """Integer-nanosecond sample stamps `t0_ns + round(k * 1e9 / rate_hz)` covering `[0, duration_s]`."""
    n = int(np.floor(duration_s * rate_hz + 1e-9)) + 1
    return t0_ns + np.round(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)


def _random_walk(rng: np.random.Generator, n: int, start: np.ndarray, step_std: float) -> np.ndarray:
    """`(n, 3)` walk starting at `start` with i.i.d. Gaussian steps of std `step_std`."""
    steps = rng.standard_normal((n, 3)) * step_std
    steps[0] = 0.0
    return start + np.cumsum(steps, axis=0)


def simulate_imu(
    traj: BodyTrajectory,
    noise: ImuNoise,
    seed: int,
    t0_ns: int = 0,
    noise_free: bool = False,
    bias_gyro0: np.ndarray | None = None,
    bias_accel0: np.ndarray | None = None,
) -> SimulatedImu:
    """Sample the trajectory's IMU at `noise.rate_hz` over `[0, traj.duration_s]`.

    Args:
        traj: the true motion; IMU time `t0_ns + t * 1e9` corresponds to trajectory time `t`.
        noise: densities, rate and gravity magnitude.
        seed: seeds noise, bias walk and the initial biases (drawn when not given).
        t0_ns: the stamp of the first sample.
        noise_free: exact measurements, zero biases.
        bias_gyro0: the gyro bias at the first sample `(3,)`.
        bias_accel0: the accelerometer bias at the first sample `(3,)`.
    """
    t_ns = imu_sample_times_ns(traj.duration_s, noise.rate_hz, t0_ns)
    motion = traj.sample((t_ns - t0_ns) * 1e-9)
    g_W = np.array([0.0, 0.0, -noise.gravity])
    gyro = motion.omega_B.copy()
    accel = np.einsum("nji,nj->ni", motion.R_W_B, motion.a_W - g_W)
    n = len(t_ns)
    if noise_free:
        zeros = np.zeros((n, 3))
        return SimulatedImu(ImuBatch(t_ns, gyro, accel), zeros, zeros.copy())
    rng = np.random.default_rng(seed)
    b_g0 = rng.standard_normal(3) * INITIAL_BIAS_GYRO_STD if bias_gyro0 is None else np.asarray(bias_gyro0, float)
    b_a0 = rng.standard_normal(3) * INITIAL_BIAS_ACCEL_STD if bias_accel0 is None else np.asarray(bias_accel0, float)
    dt = 1.0 / noise.rate_hz
    bias_gyro = _random_walk(rng, n, b_g0, noise.gyro_random_walk * np.sqrt(dt))
    bias_accel = _random_walk(rng, n, b_a0, noise.accel_random_walk * np.sqrt(dt))
    gyro += bias_gyro + rng.standard_normal((n, 3)) * noise.gyro_noise_density * np.sqrt(noise.rate_hz)
    accel += bias_accel + rng.standard_normal((n, 3)) * noise.accel_noise_density * np.sqrt(noise.rate_hz)
    return SimulatedImu(ImuBatch(t_ns, gyro, accel), bias_gyro, bias_accel)

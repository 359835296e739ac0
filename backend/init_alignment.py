"""Visual-inertial alignment of a moving start: the gyro's rotations for its bundle adjustment, then scale,
gravity and velocities by linear least squares.

Preintegration here is plain numpy (zero-order hold): the alignment needs it at several gyro biases and frame pairs,
before any GTSAM state exists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.backend.gyro_rotation_factor import GyroRotation
from mdvio.types import ImuBatch


@dataclass
class _Delta:
    """Preintegrated IMU between two frames at a given gyro bias (bias_accel = 0)."""

    dt: float
    dR: np.ndarray
    dv: np.ndarray
    dp: np.ndarray


def held_samples(imu: ImuBatch, t0_ns: int, t1_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gyro `(m, 3)`, accel `(m, 3)` and how long each is held (s) over `[t0_ns, t1_ns)` (zero-order hold).

    Before the first / after the last sample, the nearest sample is held."""
    i0 = max(int(np.searchsorted(imu.t_ns, t0_ns, side="right")) - 1, 0)
    i1 = max(int(np.searchsorted(imu.t_ns, t1_ns, side="left")), i0 + 1)
    idx = np.arange(i0, i1)
    starts = imu.t_ns[idx].astype(np.int64)
    starts[0] = t0_ns  # sample i0 is the last one at or before t0, or the first one, held back to t0
    nxt = np.r_[imu.t_ns[idx[1:]].astype(np.int64), imu.t_ns[i1] if i1 < len(imu) else t1_ns]
    dt = (np.minimum(nxt, t1_ns) - starts) * 1e-9
    keep = dt > 0
    return imu.gyro[idx][keep], imu.accel[idx][keep], dt[keep]


def gyro_rotation(gyro: np.ndarray, dt: np.ndarray, bias_gyro: np.ndarray) -> np.ndarray:
    """The body rotation over held samples (`held_samples`' gyro and durations) at gyro bias `bias_gyro`."""
    dR = np.eye(3)
    for step in Rotation.from_rotvec((gyro - bias_gyro) * dt[:, None]).as_matrix():
        dR = dR @ step
    return dR


def preintegrate(held: tuple[np.ndarray, np.ndarray, np.ndarray], bias_gyro: np.ndarray) -> _Delta:
    """Euler preintegration of rotation, velocity and position over one interval's `held_samples`."""
    gyro, accel, dts = held
    dR, dv, dp = np.eye(3), np.zeros(3), np.zeros(3)
    steps = Rotation.from_rotvec((gyro - bias_gyro) * dts[:, None]).as_matrix()
    for step, f, dt in zip(steps, accel, dts, strict=True):
        a = dR @ f
        dp += dv * dt + 0.5 * a * dt * dt
        dv += a * dt
        dR = dR @ step
    return _Delta(float(dts.sum()), dR, dv, dp)


def _compose(a: _Delta, b: _Delta) -> _Delta:
    """The preintegration over `a`'s interval followed by `b`'s."""
    return _Delta(a.dt + b.dt, a.dR @ b.dR, a.dv + a.dR @ b.dv, a.dp + a.dv * b.dt + a.dR @ b.dp)


def from_first(deltas: list[_Delta]) -> list[_Delta]:
    """Consecutive preintegrations (frame i to i+1) chained into frame 0 to frame i+1, for every i."""
    out = [deltas[0]]
    for d in deltas[1:]:
        out.append(_compose(out[-1], d))
    return out


def _tangent_basis(g: np.ndarray) -> np.ndarray:
    a = g / np.linalg.norm(g)
    tmp = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    b1 = np.cross(a, tmp)
    b1 /= np.linalg.norm(b1)
    return np.stack([b1, np.cross(a, b1)], axis=1)  # (3, 2)


@dataclass
class Alignment:
    """The linear alignment's scale, gravity and velocities, and how well its window determines the scale."""

    scale: float
    g_C0: np.ndarray  # (3,), |g| fixed
    v_C0: np.ndarray  # (n, 3), one per frame
    # the scale's standard deviation relative to the scale, from the final solve's residuals (noise and structure
    # errors alike raise it): a window whose motion barely excites the IMU trades scale against tilt
    scale_rel_sigma: float


def solve_scale_gravity_velocity(
    c: list[np.ndarray], R: list[np.ndarray], deltas: list[_Delta], t_B_C: np.ndarray, gravity: float
) -> Alignment:
    """Linear alignment in the first camera's frame, every frame tied to the first.

    Unknowns: the first velocity `v_0` (frame C0), gravity `g` (C0), scale `s`. For each frame i, with `T_i`,
    `dp_0i`, `dv_0i` the preintegration from frame 0 (`deltas` are neighbour to neighbour, chained here):
      s (c_i - c_0) - v_0 T_i - T_i^2/2 g = R_0 dp_0i + (R_i - R_0) t_B_C
    and then `v_i = v_0 + T_i g + R_0 dv_0i`; `c_i` are the up-to-scale camera centres, `R_i = R_C0_Bi`.
    VINS-Mono's form (every neighbour pair, a free velocity per frame) takes the scale from the second
    differences of the centres, which 1 px noise swamps over 0.1 s, so its scale comes out far too small
    (`tests/backend/test_initialization.py` checks this one's). Gravity is then refined with |g| fixed.
    """
    total = from_first(deltas)

    def solve(g_fixed: np.ndarray | None, basis: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The least-squares unknowns `(v_0, g or its tangent step, s)`, and the system `A`, `b` they solve."""
        ng = 3 if g_fixed is None else 2
        A = np.zeros((3 * len(total), 3 + ng + 1))
        b = np.zeros(3 * len(total))
        for i, d in enumerate(total):
            r, G = 3 * i, -0.5 * d.dt**2 * np.eye(3)
            A[r : r + 3, :3] = -d.dt * np.eye(3)
            A[r : r + 3, -1] = c[i + 1] - c[0]
            b[r : r + 3] = R[0] @ d.dp + (R[i + 1] - R[0]) @ t_B_C
            if g_fixed is None:
                A[r : r + 3, 3:6] = G
            else:
                assert basis is not None, "a fixed gravity comes with its tangent basis"
                A[r : r + 3, 3:5] = G @ basis
                b[r : r + 3] -= G @ g_fixed
        return np.linalg.lstsq(A, b, rcond=None)[0], A, b

    x = solve(None, None)[0]
    g = x[3:6]
    for _ in range(4):
        g = g / np.linalg.norm(g) * gravity
        basis = _tangent_basis(g)
        x, A, b = solve(g, basis)
        g = g + basis @ x[3:5]
    g = g / np.linalg.norm(g) * gravity
    v0 = x[:3]
    v = [v0] + [v0 + d.dt * g + R[0] @ d.dv for d in total]
    scale = float(x[-1])
    # the final solve's scale variance: its residuals' variance times the scale's entry of (A^T A)^-1
    residual = A @ x - b
    scale_var = float(residual @ residual) / max(len(b) - A.shape[1], 1) * float(np.linalg.pinv(A.T @ A)[-1, -1])
    return Alignment(scale, g, np.stack(v), float(np.sqrt(scale_var)) / max(abs(scale), 1e-12))


GYRO_ROTATION_FLOOR_RAD = 1e-4  # sigma floor of one interval's gyro rotation: integration, first-order bias


def gyro_rotations(held: list[tuple], R_B_C: np.ndarray, gyro_sigma: float) -> list[GyroRotation]:
    """The camera rotation `R_Ci_Ci+1` the gyro measured over each neighbour pair at zero bias, its change with
    the bias and its sigma: the white noise (`gyro_sigma` per sample, rad/s) over the interval."""
    out, eps = [], 1e-4
    for gyro, _, dt in held:
        R0 = gyro_rotation(gyro, dt, np.zeros(3))
        J_B = np.stack(
            [Rotation.from_matrix(R0.T @ gyro_rotation(gyro, dt, eps * e)).as_rotvec() / eps for e in np.eye(3)], axis=1
        )
        T = float(dt.sum())
        sigma = max(gyro_sigma * np.sqrt(T * float(dt.mean())), GYRO_ROTATION_FLOOR_RAD)
        out.append(GyroRotation(R_B_C.T @ R0 @ R_B_C, R_B_C.T @ J_B, float(sigma)))
    return out

"""Rigid transforms as 4x4 numpy arrays `T_a_b` (p_a = T_a_b @ p_b), per docs/conventions.md."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.errors import InputError

ROTATION_TOL = 1e-5  # max |R^T R - I|, |det R - 1| accepted: hand-edited files print ~6 digits


def make_T(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The 4x4 transform with rotation `R (3, 3)` and translation `t (3,)`."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float)
    T[:3, 3] = np.asarray(t, dtype=float).reshape(3)
    return T


def inv_T(T: np.ndarray) -> np.ndarray:
    """The inverse of a rigid transform: `inv_T(T_a_b) = T_b_a`, exact (no general matrix inverse)."""
    R = T[:3, :3]
    return make_T(R.T, -R.T @ T[:3, 3])


def extrinsic_error_T(error: Sequence[float]) -> np.ndarray:
    """The 4x4 error `T_err` of `(roll, pitch, yaw[, x, y, z])` (degrees, metres), meant to right-multiply a
    camera extrinsic: `T_B_C_stated = T_B_C_true @ T_err`, so the error is expressed in the camera frame.

    Rotation `Rz(yaw) @ Ry(pitch) @ Rx(roll)` about the camera's axes (x right, y down, z forward), translation
    `(x, y, z)` in the camera frame (zero when only the three angles are given). A ValueError unless 3 or 6 numbers.
    """
    values = [float(v) for v in error]
    if len(values) not in (3, 6):
        raise ValueError(f"extrinsic error: expected 3 or 6 numbers (roll, pitch, yaw[, x, y, z]), got {len(values)}")
    roll, pitch, yaw = values[:3]
    # extrinsic "xyz" (axes fixed while turning) is the product Rz(yaw) @ Ry(pitch) @ Rx(roll)
    R_err = Rotation.from_euler("xyz", [roll, pitch, yaw], degrees=True).as_matrix()
    return make_T(R_err, np.asarray(values[3:]) if len(values) == 6 else np.zeros(3))


def transform_points(T_a_b: np.ndarray, p_b: np.ndarray) -> np.ndarray:
    """Points `p_b (N, 3)` expressed in frame a: `(N, 3)`."""
    return np.asarray(p_b, dtype=float) @ T_a_b[:3, :3].T + T_a_b[:3, 3]


def validate_T(T: object, where: str, tol: float = ROTATION_TOL) -> np.ndarray:
    """`T` as a float 4x4 rigid transform, or an InputError naming `where` (e.g. "cam0/sensor.yaml: T_BS").

    Checks the shape, finiteness, the last row (0, 0, 0, 1) and that the rotation block is orthonormal with
    determinant +1 to `tol`.
    """
    try:
        T = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as err:
        raise InputError(f"{where}: not a numeric 4x4 matrix ({err})") from None
    if T.shape != (4, 4):
        raise InputError(f"{where}: expected a 4x4 matrix, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise InputError(f"{where}: holds NaN or inf")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=tol):
        raise InputError(f"{where}: last row is {T[3].tolist()}, expected [0, 0, 0, 1]")
    R = T[:3, :3]
    ortho_err = np.abs(R.T @ R - np.eye(3)).max()
    if ortho_err > tol or abs(np.linalg.det(R) - 1.0) > tol:
        raise InputError(f"{where}: rotation block is not a rotation (|R^T R - I| = {ortho_err:.2e})")
    return T


def skew(v: np.ndarray) -> np.ndarray:
    """`(..., 3) -> (..., 3, 3)` cross-product matrices."""
    if v.ndim == 1:  # the common single vector, without the stacking's overhead
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    z = np.zeros(v.shape[:-1])
    return np.stack(
        [
            np.stack([z, -v[..., 2], v[..., 1]], -1),
            np.stack([v[..., 2], z, -v[..., 0]], -1),
            np.stack([-v[..., 1], v[..., 0], z], -1),
        ],
        -2,
    )

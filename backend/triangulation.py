"""Small numpy geometry for track gating: DLT triangulation, reprojection errors, rotation-free parallax."""

from __future__ import annotations

import numpy as np


def triangulate_dlt(T_W_C: np.ndarray, xy: np.ndarray) -> np.ndarray | None:
    """Linear (DLT) triangulation of one point seen in several cameras.

    Args:
        T_W_C: `(N, 4, 4)` camera poses in the world.
        xy: `(N, 2)` normalised image coordinates.

    Returns:
        `(3,)` world point, or None when the system is degenerate.
    """
    T_C_W = np.linalg.inv(T_W_C)
    P = T_C_W[:, :3, :]  # (N, 3, 4)
    A = np.concatenate([xy[:, :1] * P[:, 2] - P[:, 0], xy[:, 1:] * P[:, 2] - P[:, 1]], axis=0)
    _, s, vt = np.linalg.svd(A)
    X = vt[-1]
    if abs(X[3]) < 1e-12 or s[-2] < 1e-9:
        return None
    return X[:3] / X[3]


def reprojection_errors(T_W_C: np.ndarray, xy: np.ndarray, p_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reprojection errors `(N,)` in normalised units and depths `(N,)` of `p_W` in each camera."""
    T_C_W = np.linalg.inv(T_W_C)
    p_C = np.einsum("nij,j->ni", T_C_W[:, :3, :3], p_W) + T_C_W[:, :3, 3]
    z = p_C[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        proj = p_C[:, :2] / z[:, None]
    err = np.linalg.norm(proj - xy, axis=1)
    err[~np.isfinite(err)] = np.inf
    return err, z


def parallax_rad(R_W_C: np.ndarray, xy: np.ndarray) -> float:
    """Largest angle (rad) between the world-frame bearing of the first observation and the others.

    Rotation is compensated, so pure rotation gives zero parallax. `R_W_C (N, 3, 3)`, `xy (N, 2)`.
    """
    f = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    f /= np.linalg.norm(f, axis=1, keepdims=True)
    b = np.einsum("nij,nj->ni", R_W_C, f)
    cos = np.clip(b[1:] @ b[0], -1.0, 1.0)
    return float(np.arccos(cos).max()) if len(cos) else 0.0

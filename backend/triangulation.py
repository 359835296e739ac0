"""Small numpy geometry for track gating, batched over tracks: DLT triangulation, reprojection errors, parallax.

Every function takes a batch of `T` tracks padded to `K` observations: camera poses `T_C_W (T, K, 4, 4)`,
normalised image coordinates `xy (T, K, 2)` and `mask (T, K)` (which slots hold an observation). Gating every
track of a keyframe in one call costs a few numpy calls instead of a few per track, which would otherwise
dominate the backend's time at a frontend's track counts (`bench/bench_backend.py` times each keyframe).
"""

from __future__ import annotations

import numpy as np


def triangulate_dlt(T_C_W: np.ndarray, xy: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear (DLT) triangulation of each track's point from its masked observations.

    Returns:
        `(T, 3)` world points and `(T,)` bool: False where the system is degenerate (point undefined).
    """
    # Origin at each track's first camera centre: world coordinates tens of metres away make A ill-conditioned.
    R, t = T_C_W[..., :3, :3], T_C_W[..., :3, 3]
    origin = -np.einsum("tji,tj->ti", R[:, 0], t[:, 0])
    P = np.concatenate([R, (t + np.einsum("tkij,tj->tki", R, origin))[..., None]], axis=-1)  # (T, K, 3, 4)
    rows_x = xy[..., :1] * P[..., 2, :] - P[..., 0, :]
    rows_y = xy[..., 1:] * P[..., 2, :] - P[..., 1, :]
    A = np.concatenate([rows_x, rows_y], axis=1) * np.concatenate([mask, mask], axis=1)[..., None]
    _, s, vt = np.linalg.svd(A, full_matrices=False)
    X = vt[:, -1]
    ok = (np.abs(X[:, 3]) >= 1e-12) & (s[:, -2] >= 1e-9)
    w = np.where(ok, X[:, 3], 1.0)
    return X[:, :3] / w[:, None] + origin, ok


def reprojection_errors(T_C_W: np.ndarray, xy: np.ndarray, p_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reprojection errors `(T, K)` in normalised units and depths `(T, K)` of the points `p_W (T, 3)`."""
    p_C = np.einsum("tkij,tj->tki", T_C_W[..., :3, :3], p_W) + T_C_W[..., :3, 3]
    z = p_C[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        err = np.linalg.norm(p_C[..., :2] / z[..., None] - xy, axis=-1)
    err[~np.isfinite(err)] = np.inf
    return err, z


def parallax_rad(R_W_C: np.ndarray, xy: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Largest angle (rad) between the world-frame bearing of each track's first observation and its others.

    Rotation is compensated, so pure rotation gives zero parallax. `R_W_C (T, K, 3, 3)`; slot 0 must be valid.
    """
    b = bearings_W(R_W_C, xy)
    cos = np.clip(np.einsum("tki,ti->tk", b, b[:, 0]), -1.0, 1.0)
    return np.arccos(np.where(mask, cos, 1.0)).max(axis=1)


def bearings_W(R_W_C: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Unit world-frame bearings `(T, K, 3)` of normalised observations `xy (T, K, 2)` from cameras `R_W_C`."""
    f = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
    f /= np.linalg.norm(f, axis=-1, keepdims=True)
    return np.einsum("tkij,tkj->tki", R_W_C, f)


def direction_errors(R_W_C: np.ndarray, xy: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Angles `(T, K)` (rad) between each masked observation's world bearing and its track's mean bearing: how far
    the observations are from one point at infinity (a track seen only under rotation has them all at noise)."""
    b = bearings_W(R_W_C, xy)
    d = np.einsum("tki,tk->ti", b, mask.astype(float))
    d /= np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    cos = np.clip(np.einsum("tki,ti->tk", b, d), -1.0, 1.0)
    return np.where(mask, np.arccos(cos), 0.0)

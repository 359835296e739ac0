"""Trajectory alignment: Umeyama's least-squares similarity (SE3 / Sim3) and the 4-DoF position-yaw variant.

Umeyama, "Least-squares estimation of transformation parameters between two point patterns", PAMI 1991.
"""

from __future__ import annotations

import numpy as np

from mdvio.eval.errors import EvaluationError

ALIGN_MODES = ("se3", "sim3", "posyaw", "none")


def umeyama(src: np.ndarray, dst: np.ndarray, with_scale: bool) -> tuple[float, np.ndarray, np.ndarray]:
    """The similarity `(s, R, t)` minimising sum ||dst - (s R src + t)||^2 over `(N, 3)` point sets.

    Raises EvaluationError when the points do not fix a rotation (all equal or collinear).
    """
    src, dst = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    if len(src) < 3:
        raise EvaluationError(f"degenerate alignment: {len(src)} pose pairs, at least 3 needed")
    mu_src, mu_dst = src.mean(axis=0), dst.mean(axis=0)
    src_c, dst_c = src - mu_src, dst - mu_dst
    sigma2_src = (src_c**2).sum() / len(src)  # eq. 36
    cov = dst_c.T @ src_c / len(src)  # eq. 38
    U, d, Vt = np.linalg.svd(cov)
    if np.count_nonzero(d > 1e-12 * max(d[0], 1e-300)) < 2 or d[0] < 1e-18:
        raise EvaluationError("degenerate alignment: the trajectory positions are all equal or collinear")
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:  # eq. 39: keep a proper rotation
        S[2, 2] = -1.0
    R = U @ S @ Vt  # eq. 40
    s = float(np.trace(np.diag(d) @ S) / sigma2_src) if with_scale else 1.0  # eq. 42
    t = mu_dst - s * R @ mu_src  # eq. 41
    return s, R, t


def align_posyaw(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """The rotation about z plus translation `(1, R_z, t)` minimising sum ||dst - (R_z src + t)||^2.

    The natural alignment for VIO, where roll and pitch are observable through gravity. Closed form:
    yaw = atan2(sum(x_s y_d - y_s x_d), sum(x_s x_d + y_s y_d)) over centred points.
    """
    src, dst = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    if len(src) < 2:
        raise EvaluationError(f"degenerate alignment: {len(src)} pose pairs, at least 2 needed")
    mu_src, mu_dst = src.mean(axis=0), dst.mean(axis=0)
    a, b = src[:, :2] - mu_src[:2], dst[:, :2] - mu_dst[:2]
    cos_term = (a * b).sum()
    sin_term = (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()
    if np.hypot(cos_term, sin_term) < 1e-18:
        raise EvaluationError("degenerate alignment: the horizontal positions are all equal, yaw is undefined")
    yaw = np.arctan2(sin_term, cos_term)
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return 1.0, R, mu_dst - R @ mu_src


def alignment(src: np.ndarray, dst: np.ndarray, mode: str) -> tuple[float, np.ndarray, np.ndarray]:
    """The transform of `mode` (one of ALIGN_MODES) taking `src` points onto `dst` points."""
    if mode == "se3":
        return umeyama(src, dst, with_scale=False)
    if mode == "sim3":
        return umeyama(src, dst, with_scale=True)
    if mode == "posyaw":
        return align_posyaw(src, dst)
    if mode == "none":
        return 1.0, np.eye(3), np.zeros(3)
    raise EvaluationError(f"unknown alignment {mode!r}; expected one of {', '.join(ALIGN_MODES)}")

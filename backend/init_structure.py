"""Up-to-scale structure from motion over a moving start's first frames (camera poses in the first camera's frame).

Essential matrix between the first frame and a later one, PnP registration of the others, and a bundle
adjustment (GTSAM projection factors and the gyro's rotations) that also estimates the gyro bias.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import gtsam
import numpy as np
from gtsam.symbol_shorthand import L, X
from scipy.spatial.transform import Rotation

from mdvio.backend.config import MovingStartConfig
from mdvio.backend.gyro_rotation_factor import GyroRotation, gyro_rotation_factor
from mdvio.types import FrameObservations

MIN_SHARED_TRACKS = 15  # tracks the first alignment frame must share with its two-view partner


def shared_tracks(a: FrameObservations, b: FrameObservations) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Track ids two frames share and their normalised coordinates in each."""
    ids, ia, ib = np.intersect1d(a.track_ids, b.track_ids, return_indices=True)
    return ids, a.xy[ia], b.xy[ib]


def _relative_pose(
    a: FrameObservations, b: FrameObservations, cfg: MovingStartConfig, focal_px: float, R_a_b_gyro: np.ndarray | None
) -> tuple | None:
    """`(T_a_b, {track id: point in frame a})` from the essential matrix; None without enough tracks or parallax,
    or when its rotation is more than `cfg.init_max_rotation_gap_deg` off the gyro's `R_a_b_gyro`."""
    ids, xa, xb = shared_tracks(a, b)
    if len(ids) < MIN_SHARED_TRACKS:
        return None
    thr = 1.5 / focal_px
    E, mask = cv2.findEssentialMat(xa, xb, focal=1.0, pp=(0.0, 0.0), method=cv2.RANSAC, prob=0.999, threshold=thr)
    if E is None or E.shape != (3, 3):
        return None
    _, R_ba, t_ba, mask = cv2.recoverPose(E, xa, xb, focal=1.0, pp=(0.0, 0.0), mask=mask)
    inl = mask.ravel() > 0
    if inl.sum() < 12 or (R_a_b_gyro is not None and _angle_deg(R_ba @ R_a_b_gyro) > cfg.init_max_rotation_gap_deg):
        return None
    # Rotation-compensated parallax: only translation makes structure observable.
    xah = np.c_[xa, np.ones(len(xa))] @ R_ba.T
    parallax = np.median(np.linalg.norm(xah[:, :2] / xah[:, 2:] - xb, axis=1)[inl]) * focal_px
    if parallax < cfg.init_min_parallax_px:
        return None
    T_b_a = np.eye(4)
    T_b_a[:3, :3], T_b_a[:3, 3] = R_ba, t_ba.ravel()
    T_a_b = np.linalg.inv(T_b_a)
    points = {}
    for tid, pa, pb in zip(ids[inl].tolist(), xa[inl], xb[inl], strict=True):
        p = _triangulate(np.eye(4), T_a_b, pa, pb)
        if p is not None:
            points[int(tid)] = p
    return T_a_b, points


def _angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.linalg.norm(Rotation.from_matrix(R).as_rotvec())))


def _anchor_pair(
    frames: list[FrameObservations], cfg: MovingStartConfig, focal_px: float, R_0_gyro: list | None
) -> tuple | None:
    """The first frame and the latest frame it still has enough shared tracks and parallax with."""
    for j in range(len(frames) - 1, 0, -1):
        rel = _relative_pose(frames[0], frames[j], cfg, focal_px, None if R_0_gyro is None else R_0_gyro[j])
        if rel is not None:
            return j, *rel
    return None


def _register(frame: FrameObservations, points: dict[int, np.ndarray], focal_px: float) -> np.ndarray | None:
    """The frame's camera pose `T_0_C` by PnP on the known points; None with fewer than 8 of them or no fit."""
    sel = [i for i, tid in enumerate(frame.track_ids.tolist()) if tid in points]
    if len(sel) < 8:
        return None
    obj = np.array([points[int(frame.track_ids[i])] for i in sel])
    ok, rvec, tvec, _ = cv2.solvePnPRansac(
        obj, frame.xy[sel].astype(float), np.eye(3), None, reprojectionError=3.0 / focal_px, iterationsCount=100
    )
    if not ok:
        return None
    T_C_0 = np.eye(4)
    T_C_0[:3, :3], T_C_0[:3, 3] = cv2.Rodrigues(rvec)[0], tvec.ravel()
    return np.linalg.inv(T_C_0)


def _add_points(i: int, poses: dict[int, np.ndarray], seen: dict, points: dict[int, np.ndarray]) -> None:
    """Triangulate the tracks frame `i` sees that are not points yet, with their farthest posed frame."""
    for tid, obs in seen.items():
        if tid in points or i not in obs:
            continue
        others = [k for k in obs if k != i and k in poses]
        if others:
            k = max(others, key=lambda k: abs(k - i))
            p = _triangulate(poses[i], poses[k], obs[i], obs[k])
            if p is not None:
                points[tid] = p


def up_to_scale_structure(
    frames: list[FrameObservations],
    cfg: MovingStartConfig,
    focal_px: float,
    R_0_gyro: list[np.ndarray] | None = None,
) -> tuple[list[np.ndarray], int] | None:
    """Camera poses `T_C0_Ci` (unit-less translation) of every frame, and the frame `j` that fixes their scale.

    The first frame and the latest one it shares enough tracks and parallax with give the essential matrix
    and the first points (`|t_C0_Cj| = 1`); every other frame is registered by PnP in turn and adds the tracks
    it sees (`bundle_adjust` refines it all). Needing one pair that spans the whole window would delay the start
    wherever the camera pans and the window's ends share few tracks (`tests/backend/test_initialization.py`).
    `R_0_gyro`: the camera rotations `R_C0_Ci` the gyro measured, to check the essential matrix's. None when it
    cannot. `focal_px`: the camera's focal length, px.
    """
    pair = _anchor_pair(frames, cfg, focal_px, R_0_gyro)
    if pair is None:
        return None
    j, T_0_j, points = pair
    seen = track_observations(frames)
    poses = {0: np.eye(4), j: T_0_j}
    for i in [*range(1, j), *range(j + 1, len(frames))]:
        T = _register(frames[i], points, focal_px)
        if T is None:
            return None
        poses[i] = T
        _add_points(i, poses, seen, points)
    return [poses[i] for i in range(len(frames))], j


def track_observations(frames: list[FrameObservations]) -> dict[int, dict[int, np.ndarray]]:
    """Track id -> {frame index: normalised xy}, frames in order."""
    obs: dict[int, dict[int, np.ndarray]] = {}
    for i, frame in enumerate(frames):
        for tid, xy in zip(frame.track_ids.tolist(), frame.xy, strict=True):
            obs.setdefault(int(tid), {})[i] = xy
    return obs


def _triangulate(T_C0_a: np.ndarray, T_C0_b: np.ndarray, xa: np.ndarray, xb: np.ndarray) -> np.ndarray | None:
    """A point (frame C0) from two normalised observations; None when behind either camera."""
    Pa, Pb = np.linalg.inv(T_C0_a)[:3], np.linalg.inv(T_C0_b)[:3]
    Xh = cv2.triangulatePoints(Pa, Pb, xa.reshape(2, 1), xb.reshape(2, 1)).ravel()
    if abs(Xh[3]) < 1e-12:
        return None
    p = Xh[:3] / Xh[3]
    return p if (Pa @ np.r_[p, 1.0])[2] > 0 and (Pb @ np.r_[p, 1.0])[2] > 0 else None


BIAS = gtsam.symbol("g", 0)


@dataclass
class Adjusted:
    """A bundle adjustment's camera poses `T_C0_Ci`, and the gyro bias with its largest standard deviation."""

    poses: list[np.ndarray]
    bias_gyro: np.ndarray
    bias_sigma: float


def _projection_factors(
    frames: list[FrameObservations],
    poses: list[np.ndarray],
    pixel_sigma: float,
    j: int,
    graph: gtsam.NonlinearFactorGraph,
    values: gtsam.Values,
) -> int:
    """Every track seen in 3+ frames as a landmark with Huber-robust projection factors; returns their count."""
    K = gtsam.Cal3_S2(1.0, 1.0, 0.0, 0.0, 0.0)
    noise = gtsam.noiseModel.Robust.Create(
        gtsam.noiseModel.mEstimator.Huber.Create(1.345), gtsam.noiseModel.Isotropic.Sigma(2, pixel_sigma)
    )
    n_points = 0
    for by_frame in track_observations(frames).values():
        seen = list(by_frame.items())
        if len(seen) < 3:
            continue
        (ia, xa), (ib, xb) = seen[0], seen[-1]
        p = _triangulate(poses[ia], poses[ib], xa, xb)
        if p is None or np.linalg.norm(p) > 1e3 * np.linalg.norm(poses[j][:3, 3]):
            continue
        values.insert(L(n_points), gtsam.Point3(p))
        for i, xy in seen:
            graph.add(gtsam.GenericProjectionFactorCal3_S2(gtsam.Point2(xy), noise, X(i), L(n_points), K))
        n_points += 1
    return n_points


def _bias_covariance(graph: gtsam.NonlinearFactorGraph, result: gtsam.Values, baseline: float) -> np.ndarray:
    """The bias's marginal covariance. A far point's depth is all but unconstrained (Cholesky found it
    indeterminate); a prior 100 baselines wide on every point settles that without touching the bias."""
    regular = gtsam.NonlinearFactorGraph(graph)
    loose = gtsam.noiseModel.Isotropic.Sigma(3, 100.0 * baseline)
    for key in gtsam.KeyVector(result.keys()):
        if gtsam.Symbol(key).chr() == ord("l"):
            regular.add(gtsam.PriorFactorPoint3(key, result.atPoint3(key), loose))
    return gtsam.Marginals(regular, result).marginalCovariance(BIAS)


def bundle_adjust(
    frames: list[FrameObservations],
    poses: list[np.ndarray],
    pixel_sigma: float,
    j: int,
    gyro: list[GyroRotation],
    bias_sigma: float,
) -> Adjusted | None:
    """Poses `T_C0_Ci` refined with every track seen in 3+ of the frames and the gyro's rotations (`gyro`, one
    per neighbour pair, at zero bias), the gyro bias estimated with them under a zero-mean prior of `bias_sigma`.
    `pixel_sigma`: an observation's noise in normalised units.

    From vision alone a short, narrow-view window confuses rotation with sideways translation (bas-relief); held
    to the gyro at an assumed zero bias, real data with EuRoC's large bias (0.077 rad/s) diverge (`pytest
    tests/backend/test_eqvio.py -k in_flight`). The gauge: the first pose is held, and camera `j` stays at its
    distance from the first (the scale).
    """
    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    for i, T in enumerate(poses):
        values.insert(X(i), gtsam.Pose3(T))
    if _projection_factors(frames, poses, pixel_sigma, j, graph, values) < MIN_SHARED_TRACKS:
        return None
    graph.add(gtsam.PriorFactorPose3(X(0), gtsam.Pose3(poses[0]), gtsam.noiseModel.Isotropic.Sigma(6, 1e-4)))
    baseline = float(np.linalg.norm(poses[j][:3, 3] - poses[0][:3, 3]))
    graph.add(gtsam.RangeFactorPose3(X(0), X(j), baseline, gtsam.noiseModel.Isotropic.Sigma(1, 1e-4 * baseline)))
    values.insert(BIAS, np.zeros(3))
    graph.add(gtsam.PriorFactorVector(BIAS, np.zeros(3), gtsam.noiseModel.Isotropic.Sigma(3, bias_sigma)))
    for i, meas in enumerate(gyro):
        graph.add(gyro_rotation_factor(meas, np.zeros(3), X(i), X(i + 1), BIAS))
    try:
        result = gtsam.LevenbergMarquardtOptimizer(graph, values, gtsam.LevenbergMarquardtParams()).optimize()
        cov = _bias_covariance(graph, result, baseline)
    except RuntimeError:
        return None
    sigma = float(np.sqrt(np.linalg.eigvalsh(cov).max()))
    return Adjusted([result.atPose3(X(i)).matrix() for i in range(len(poses))], result.atVector(BIAS), sigma)

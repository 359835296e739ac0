"""The motion test: a static point's image path fits one point at the poses, a mover's does not."""

from __future__ import annotations

import numpy as np
import pytest

from mdvio.backend.config import MotionConfig
from mdvio.backend.motion_evidence import TrackMotionTest, static_log_likelihood_ratio

FOCAL = 460.0
K = 10  # keyframes per track, 0.9 s at 10 Hz


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _poses(centres: np.ndarray, yaws: np.ndarray) -> np.ndarray:
    """`T_C_W (K, 4, 4)` of cameras (z forward) at `centres (K, 3)`, turned by `yaws (K,)` about y."""
    T = np.tile(np.eye(4), (len(centres), 1, 1))
    for i, (c, yaw) in enumerate(zip(centres, yaws, strict=True)):
        R_W_C = _rot_y(yaw)
        T[i, :3, :3] = R_W_C.T
        T[i, :3, 3] = -R_W_C.T @ c
    return T


def _observe(T_C_W: np.ndarray, points_W: np.ndarray, rng: np.random.Generator, noise_px: float) -> np.ndarray:
    """`(K, 2)` normalised observations of `points_W (K, 3)` (one position per keyframe) with pixel noise."""
    p_C = np.einsum("kij,kj->ki", T_C_W[:, :3, :3], points_W) + T_C_W[:, :3, 3]
    return p_C[:, :2] / p_C[:, 2:] + rng.normal(0, noise_px / FOCAL, (len(points_W), 2))


def _llr(T_C_W: np.ndarray, paths: list[np.ndarray], seed: int = 0, noise_px: float = 0.5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = np.stack([_observe(T_C_W, p, rng, noise_px) for p in paths])
    poses = np.repeat(T_C_W[None], len(paths), axis=0)
    return static_log_likelihood_ratio(poses, xy, np.ones(xy.shape[:2], bool), FOCAL, MotionConfig())


def _walking_camera(speed: float = 1.3) -> np.ndarray:
    t = np.arange(K) * 0.1
    return _poses(np.stack([0.1 * np.sin(3 * t), 0 * t, speed * t], axis=1), 0.02 * np.sin(2 * t))


def test_static_points_are_static_and_lateral_movers_are_not() -> None:
    T_C_W = _walking_camera()
    rng = np.random.default_rng(1)
    static = [np.tile(rng.uniform([-4, -1, 4], [4, 1, 20]), (K, 1)) for _ in range(40)]
    t = np.arange(K)[:, None] * 0.1
    starts = [(-3, 6), (2, 8), (0, 10)]
    walkers = [np.array([x, 0.5, z]) + t * np.array([0.8, 0.0, 0.0]) for x, z in starts]
    assert (_llr(T_C_W, static) > 0).mean() >= 0.95
    assert np.all(_llr(T_C_W, walkers) < 0)


def test_a_walker_going_the_camera_way_is_seen_by_its_sideways_drift() -> None:
    """Going the camera's way at a steady pace a walker fits a static point at another depth (no test sees that
    from one camera: the belief then rests on its looks); a sideways drift of 1 m/s gives it away within the
    window (0.5 m/s does not, at 5 m over 0.9 s, with the default 2 px noise)."""
    t = np.arange(K) * 0.1
    T_C_W = _poses(np.stack([0 * t, 0 * t, 1.3 * t], axis=1), 0 * t)
    steady = np.stack([1.5 + 0 * t, 0.3 + 0 * t, 5.0 + 1.0 * t], axis=1)
    drifting = np.stack([1.5 + 1.0 * t, 0.3 + 0 * t, 5.0 + 1.0 * t], axis=1)
    assert _llr(T_C_W, [steady])[0] > 0
    assert _llr(T_C_W, [drifting])[0] < 0


def test_a_camera_that_only_turns_keeps_far_and_near_static_points_and_sees_movers() -> None:
    """No baseline: the DLT is undefined, the point at infinity fits static points; a walker does not fit it."""
    T_C_W = _poses(np.zeros((K, 3)), np.linspace(0, 0.2, K))
    rng = np.random.default_rng(2)
    static = [np.tile(rng.uniform([-4, -1, 3], [4, 1, 30]), (K, 1)) for _ in range(30)]
    t = np.arange(K)[:, None] * 0.1
    walker = np.array([0.0, 0.0, 6.0]) + t * np.array([0.6, 0.0, 0.0])
    assert (_llr(T_C_W, static) > 0).mean() >= 0.95
    assert _llr(T_C_W, [walker])[0] < 0


@pytest.mark.parametrize("noise_px", [0.3, 1.0])
def test_the_ratio_falls_as_the_residuals_grow(noise_px: float) -> None:
    T_C_W = _walking_camera()
    point = [np.tile([1.0, 0.2, 8.0], (K, 1))]
    llrs = [_llr(T_C_W, point, seed=3, noise_px=n)[0] for n in (noise_px, 3 * noise_px, 9 * noise_px)]
    assert llrs[0] > llrs[1] > llrs[2]


def test_track_motion_test_scores_tracks_with_enough_keyframes_at_the_given_poses() -> None:
    T_C_W = _walking_camera()
    T_W_B = {k: np.linalg.inv(T) for k, T in enumerate(T_C_W)}  # body = camera here
    rng = np.random.default_rng(4)
    still = _observe(T_C_W, np.tile([3.0, 0.2, 5.0], (K, 1)), rng, 0.3)  # seen with parallax
    t = np.arange(K)[:, None] * 0.1
    mover = _observe(T_C_W, np.array([-1.0, 0.2, 7.0]) + t * np.array([1.0, 0, 0]), rng, 0.3)
    test = TrackMotionTest(np.eye(4), FOCAL, MotionConfig())
    for k in range(K):
        ids, xy = (np.array([1, 2]), np.stack([still[k], mover[k]])) if k else (np.array([1]), still[:1])
        test.add(k, ids, xy)
    test.add(K - 1, np.array([3]), np.zeros((1, 2)))  # seen once: not tested
    ids, llr = test.score(T_W_B, np.array([1, 2, 3]))
    assert ids.tolist() == [1, 2]
    assert llr[0] > 0 > llr[1]
    far = _observe(T_C_W, np.tile([0.5, 0.2, 30.0], (K, 1)), rng, 0.3)  # near the focus of expansion: no parallax
    for k in range(K):
        test.add(k, np.array([4]), far[k : k + 1])
    assert test.score(T_W_B, np.array([4]))[1].tolist() == [0.0]  # a fit without parallax earns nothing
    test.drop_before(K - 2)
    assert test.score(T_W_B, np.array([1, 2]))[0].size == 0  # two keyframes left: too few to test
    assert sorted(test.history(1)) == [K - 2, K - 1]


@pytest.mark.parametrize("turn_rad", [0.0, 0.2])
def test_a_camera_that_stays_put_trusts_fits_without_parallax(turn_rad: float) -> None:
    """Standing (or only turning), no mover fits a static point, so a fit earns trust with no parallax at all;
    the same fit from a camera that walks a little more than the bound earns nothing."""
    rng = np.random.default_rng(5)
    t = np.arange(K)[:, None] * 0.1
    cases = {"standing": np.zeros((K, 3)), "walking": np.hstack([0 * t, 0 * t, 0.1 * t / t[-1]])}
    llr = {}
    for name, centres in cases.items():
        T_C_W = _poses(centres, np.linspace(0, turn_rad, K))
        T_W_B = {k: np.linalg.inv(T) for k, T in enumerate(T_C_W)}
        point = _observe(T_C_W, np.tile([0.5, 0.2, 30.0], (K, 1)), rng, 0.3)
        walker = _observe(T_C_W, np.array([-1.0, 0.2, 7.0]) + t * np.array([1.0, 0, 0]), rng, 0.3)
        test = TrackMotionTest(np.eye(4), FOCAL, MotionConfig(trust_still_baseline_m=0.05))
        for k in range(K):
            test.add(k, np.array([1, 2]), np.stack([point[k], walker[k]]))
        llr[name] = test.score(T_W_B, np.array([1, 2]))[1]
    assert llr["standing"][0] > 0 > llr["standing"][1]
    assert llr["walking"][0] == 0.0 and llr["walking"][1] < 0

"""Alignment and metrics: known transforms are recovered exactly; noise-free errors are zero."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mdvio.eval.align import align_posyaw, alignment, umeyama
from mdvio.eval.errors import EvaluationError
from mdvio.eval.evaluate import compare
from mdvio.eval.metrics import error_stats, final_drift, rpe_pairs
from mdvio.eval.trajectory import Trajectory


def _random_trajectory(rng: np.random.Generator, n: int = 200) -> Trajectory:
    t = np.arange(n) * 0.05
    p = np.cumsum(rng.normal(0, 0.2, size=(n, 3)), axis=0)
    R = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.05, size=(n, 3)), axis=0)).as_matrix()
    return Trajectory(t, p, R)


def test_umeyama_recovers_known_similarity(rng):
    traj = _random_trajectory(rng)
    R_true = Rotation.from_rotvec([0.3, -1.1, 2.0]).as_matrix()
    t_true, s_true = np.array([4.0, -2.5, 10.0]), 1.7
    moved = s_true * traj.p @ R_true.T + t_true
    s, R, t = umeyama(traj.p, moved, with_scale=True)
    assert s == pytest.approx(s_true, abs=1e-9)
    np.testing.assert_allclose(R, R_true, atol=1e-9)
    np.testing.assert_allclose(t, t_true, atol=1e-9)


def test_se3_ignores_scale_and_recovers_rigid_motion(rng):
    traj = _random_trajectory(rng)
    R_true = Rotation.from_rotvec([0.0, 0.4, -0.2]).as_matrix()
    moved = traj.p @ R_true.T + [1.0, 2.0, 3.0]
    s, R, t = umeyama(traj.p, moved, with_scale=False)
    assert s == 1.0
    np.testing.assert_allclose(R, R_true, atol=1e-9)
    np.testing.assert_allclose(t, [1.0, 2.0, 3.0], atol=1e-9)


def test_posyaw_recovers_yaw_and_translation_only(rng):
    traj = _random_trajectory(rng)
    R_true = Rotation.from_euler("z", 2.5).as_matrix()
    moved = traj.p @ R_true.T + [0.5, -7.0, 1.0]
    _, R, t = align_posyaw(traj.p, moved)
    np.testing.assert_allclose(R, R_true, atol=1e-9)
    np.testing.assert_allclose(t, [0.5, -7.0, 1.0], atol=1e-9)
    # A tilt cannot be absorbed: the 4-DoF alignment leaves a residual the 6-DoF one removes.
    tilted = traj.p @ Rotation.from_euler("x", 0.2).as_matrix().T
    _, R4, t4 = align_posyaw(traj.p, tilted)
    assert np.abs(traj.p @ R4.T + t4 - tilted).max() > 1e-2


@pytest.mark.parametrize("mode", ["se3", "sim3", "posyaw"])
def test_noise_free_ate_is_zero(rng, mode):
    gt = _random_trajectory(rng)
    R = Rotation.from_euler("z", -0.8).as_matrix()
    s = 0.6 if mode == "sim3" else 1.0
    est = gt.transformed(s, R, np.array([3.0, 1.0, -2.0]))
    summary = compare(gt, est, mode).summary
    assert summary["ate"]["rmse"] < 1e-9
    assert summary["ate_rot_deg"]["max"] < 1e-6
    assert summary["rpe"]["trans_m"]["max"] < 1e-9
    assert summary["final_drift_m"] < 1e-9
    assert summary["scale"] == pytest.approx(1.0 / s, rel=1e-9)


def test_n_align_uses_only_the_first_pairs(rng):
    gt = _random_trajectory(rng)
    est = Trajectory(gt.t_s, gt.p.copy(), gt.R)
    est.p[100:] += [0.0, 0.0, 1.0]  # a jump after the alignment window
    first = compare(gt, est, "se3", n_align=50).summary
    assert first["ate"]["min"] < 1e-9  # the first 50 align exactly
    assert first["ate"]["max"] == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("mode", ["se3", "sim3", "posyaw"])
def test_degenerate_alignment_is_refused(mode):
    still = np.ones((20, 3))
    with pytest.raises(EvaluationError, match="degenerate"):
        alignment(still, still, mode)


def test_collinear_positions_cannot_fix_a_rotation():
    line = np.outer(np.linspace(0, 5, 30), [1.0, 2.0, 0.5])
    with pytest.raises(EvaluationError, match="collinear"):
        umeyama(line, line, with_scale=False)


def test_error_stats_match_numpy():
    e = np.array([0.1, 0.2, 0.4, 0.8])
    stats = error_stats(e)
    assert stats["rmse"] == pytest.approx(np.sqrt(np.mean(e**2)))
    assert stats["median"] == pytest.approx(0.3)
    assert stats["std"] == pytest.approx(np.std(e))


def test_rpe_pairs_by_distance_cover_the_delta():
    t = np.arange(101.0)
    gt = Trajectory(t, np.stack([t * 0.1, 0 * t, 0 * t], axis=1))  # 0.1 m per frame
    pairs = rpe_pairs(gt, 1.0, "m")
    steps = np.diff(gt.p[pairs, 0], axis=1).ravel()
    np.testing.assert_allclose(steps, 1.0, atol=1e-9)
    assert len(pairs) == 10


def test_final_drift_of_a_loop_is_end_to_start_distance():
    t = np.linspace(0, 10, 101)
    circle = np.stack([np.cos(t * 2 * np.pi / 10), np.sin(t * 2 * np.pi / 10), 0 * t], axis=1)
    gt = Trajectory(t, circle)
    est = Trajectory(t, circle + np.outer(t / 10, [0.3, 0.4, 0.0]))  # ends 0.5 m from its start
    assert final_drift(gt, est) == pytest.approx(0.5, abs=1e-9)

"""Our ATE/RPE equal evo's on the same inputs: synthetic pairs and real published VIO estimates."""

import numpy as np
import pytest
from evo.core import metrics as evo_metrics
from evo.core import sync
from evo.tools import file_interface
from scipy.spatial.transform import Rotation

from eval.evaluate import compare
from eval.trajectory_io import read_trajectory, write_tum
from tests.conftest import shared_path


def _evo_ape(gt_path, est_path, sim3: bool, max_dt: float = 0.01) -> float:
    ref = file_interface.read_tum_trajectory_file(str(gt_path))
    est = file_interface.read_tum_trajectory_file(str(est_path))
    ref, est = sync.associate_trajectories(ref, est, max_diff=max_dt)
    est.align(ref, correct_scale=sim3)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    return ape.get_statistic(evo_metrics.StatisticsType.rmse)


def _evo_rpe_trans(gt_path, est_path) -> float:
    ref = file_interface.read_tum_trajectory_file(str(gt_path))
    est = file_interface.read_tum_trajectory_file(str(est_path))
    ref, est = sync.associate_trajectories(ref, est, max_diff=0.01)
    rpe = evo_metrics.RPE(evo_metrics.PoseRelation.translation_part, delta=1, delta_unit=evo_metrics.Unit.frames)
    rpe.process_data((ref, est))
    return rpe.get_statistic(evo_metrics.StatisticsType.rmse)


@pytest.fixture
def synthetic_pair(tmp_path, rng):
    """Ground truth at 200 Hz and a noisy, drifting, jittered estimate at 10 Hz in another world frame."""
    t_gt = 100.0 + np.arange(0, 30, 0.005)
    w = t_gt * 0.4
    T_gt = np.tile(np.eye(4), (len(t_gt), 1, 1))
    T_gt[:, :3, 3] = np.stack([3 * np.sin(w), 2 * np.cos(0.7 * w), 0.5 * np.sin(1.3 * w)], axis=1)
    T_gt[:, :3, :3] = Rotation.from_euler("zyx", np.stack([w, 0.1 * np.sin(w), 0.1 * np.cos(w)], 1)).as_matrix()
    idx = np.arange(0, len(t_gt), 20)
    t_est = t_gt[idx] + rng.uniform(-0.003, 0.003, len(idx))
    T_est = T_gt[idx].copy()
    T_est[:, :3, 3] = 1.05 * T_est[:, :3, 3] + np.cumsum(rng.normal(0, 0.01, (len(idx), 3)), axis=0)
    T_world = np.eye(4)
    T_world[:3, :3], T_world[:3, 3] = Rotation.from_euler("z", 1.2).as_matrix(), [1.0, 2.0, 0.0]
    T_est = T_world @ T_est
    write_tum(tmp_path / "gt.txt", t_gt, T_gt)
    write_tum(tmp_path / "est.txt", t_est, T_est)
    return tmp_path / "gt.txt", tmp_path / "est.txt"


@pytest.mark.parametrize(("align", "sim3"), [("se3", False), ("sim3", True)])
def test_ate_equals_evo_on_synthetic(synthetic_pair, align, sim3):
    gt_path, est_path = synthetic_pair
    ours = compare(read_trajectory(gt_path), read_trajectory(est_path), align).summary
    assert ours["pairs"] == 300
    assert ours["ate"]["rmse"] == pytest.approx(_evo_ape(gt_path, est_path, sim3), abs=1e-6)
    assert ours["ate"]["rmse"] > 0.01  # the case is not trivially zero


def test_rpe_equals_evo_on_synthetic(synthetic_pair):
    gt_path, est_path = synthetic_pair
    ours = compare(read_trajectory(gt_path), read_trajectory(est_path), "none").summary
    assert ours["rpe"]["trans_m"]["rmse"] == pytest.approx(_evo_rpe_trans(gt_path, est_path), abs=1e-6)


@pytest.mark.parametrize("seq", ["V1_02", "MH_04"])
@pytest.mark.parametrize(("align", "sim3"), [("se3", False), ("sim3", True)])
def test_ate_equals_evo_on_real_estimates(seq, align, sim3):
    cases = shared_path("acceptance", "eval_cases")
    gt_path, est_path = cases / f"{seq}_gt.txt", cases / f"{seq}_est.txt"
    ours = compare(read_trajectory(gt_path), read_trajectory(est_path), align).summary
    assert ours["ate"]["rmse"] == pytest.approx(_evo_ape(gt_path, est_path, sim3), abs=1e-6)

"""Our ATE/RPE equal evo's on the same inputs: synthetic pairs and real published VIO estimates."""

import pytest
from evo.core import metrics as evo_metrics
from evo.core import sync
from evo.tools import file_interface

from mdvio.eval.evaluate import compare
from mdvio.eval.trajectory_io import read_trajectory
from tests.helpers import evo_ape, shared_path


def _evo_rpe_trans(gt_path, est_path) -> float:
    ref = file_interface.read_tum_trajectory_file(str(gt_path))
    est = file_interface.read_tum_trajectory_file(str(est_path))
    ref, est = sync.associate_trajectories(ref, est, max_diff=0.01)
    rpe = evo_metrics.RPE(evo_metrics.PoseRelation.translation_part, delta=1, delta_unit=evo_metrics.Unit.frames)
    rpe.process_data((ref, est))
    return rpe.get_statistic(evo_metrics.StatisticsType.rmse)


@pytest.mark.parametrize(("align", "sim3"), [("se3", False), ("sim3", True)])
def test_ate_equals_evo_on_synthetic(synthetic_pair, align, sim3):
    gt_path, est_path = synthetic_pair
    ours = compare(read_trajectory(gt_path), read_trajectory(est_path), align).summary
    assert ours["pairs"] == 300
    assert ours["ate"]["rmse"] == pytest.approx(evo_ape(gt_path, est_path, sim3), abs=1e-6)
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
    assert ours["ate"]["rmse"] == pytest.approx(evo_ape(gt_path, est_path, sim3), abs=1e-6)

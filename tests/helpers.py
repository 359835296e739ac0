"""Helpers the tests share (import them from here; conftest.py holds only fixtures): the real data in
../shared/data, skipped cleanly when absent, and patch similarity."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mdvio.shared_data import shared_data_root

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = shared_data_root()


def shared_path(*parts: str) -> Path:
    """A path under ../shared/data, or skip the calling test when it is absent."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not available: {path}")
    return path


def patch_ncc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Normalised cross-correlation of each pair of patches `(N, h, w), (N, h, w) -> (N,)`."""
    a = a.reshape(len(a), -1).astype(float)
    b = b.reshape(len(b), -1).astype(float)
    a = (a - a.mean(1, keepdims=True)) / (a.std(1, keepdims=True) + 1e-6)
    b = (b - b.mean(1, keepdims=True)) / (b.std(1, keepdims=True) + 1e-6)
    return (a * b).mean(1)


def evo_ape(gt_path: Path, est_path: Path, sim3: bool, max_dt: float = 0.01) -> float:
    """evo's APE (translation RMSE, m) of two TUM files after its own SE(3) or Sim(3) alignment: the reference."""
    from evo.core import metrics as evo_metrics
    from evo.core import sync
    from evo.tools import file_interface

    ref = file_interface.read_tum_trajectory_file(str(gt_path))
    est = file_interface.read_tum_trajectory_file(str(est_path))
    ref, est = sync.associate_trajectories(ref, est, max_diff=max_dt)
    est.align(ref, correct_scale=sim3)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    return ape.get_statistic(evo_metrics.StatisticsType.rmse)


def axis_rotation(axis: str, deg: float) -> np.ndarray:
    """The 3x3 rotation by `deg` degrees about `axis` ("x", "y" or "z"), written out (not via scipy)."""
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return {
        "x": np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]),
        "y": np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]),
        "z": np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
    }[axis]

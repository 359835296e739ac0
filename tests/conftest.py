"""Shared fixtures: seeded RNGs, a short synthetic street, an estimate beside its ground truth (helpers that are
not fixtures live in `tests/helpers.py`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, so every test is repeatable."""
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def synthetic_dynamic_3s(tmp_path_factory) -> Path:
    """A 3 s `dynamic` street sequence (seed 11, EuRoC layout with labels), made once per test session."""
    from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence

    out = tmp_path_factory.mktemp("synthetic") / "dynamic_3s"
    return generate_sequence(SynthConfig("dynamic", seed=11, duration_s=3.0, cityscapes_every=0), out, progress=False)


@pytest.fixture
def synthetic_pair(tmp_path, rng) -> tuple[Path, Path]:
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
    from mdvio.eval.trajectory_io import write_tum

    write_tum(tmp_path / "gt.txt", t_gt, T_gt)
    write_tum(tmp_path / "est.txt", t_est, T_est)
    return tmp_path / "gt.txt", tmp_path / "est.txt"

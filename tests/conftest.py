"""Shared fixtures: the real data in ../shared/data (skipped cleanly when absent) and seeded RNGs."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("MDVIO_SHARED_DATA", REPO.parent / "shared" / "data"))


def shared_path(*parts: str) -> Path:
    """A path under ../shared/data, or skip the calling test when it is absent."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not available: {path}")
    return path


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, so every test is repeatable."""
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def synthetic_dynamic_3s(tmp_path_factory) -> Path:
    """A 3 s `dynamic` street sequence (seed 11, EuRoC layout with labels), made once per test session."""
    from datasets.synthetic.sequence import SynthConfig, generate_sequence

    out = tmp_path_factory.mktemp("synthetic") / "dynamic_3s"
    return generate_sequence(SynthConfig("dynamic", seed=11, duration_s=3.0, cityscapes_every=0), out, progress=False)

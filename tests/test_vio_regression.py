"""Regression of the whole pipeline on synthetic sequences with exact truth: accuracy bounds that must hold.

Each case synthesises its own short sequence (seeded), runs `vio.pipeline.run_sequence` and scores the written
trajectory. Bounds sit about twice above what was measured when they were set, so a real regression trips them.
"""

from pathlib import Path

import pytest

from datasets.euroc import open_euroc
from datasets.synthetic.sequence import SynthConfig, generate_sequence
from vio.config import PipelineConfig
from vio.pipeline import run_sequence
from vio.run_scoring import score_run


def _run(tmp_path: Path, synth: SynthConfig) -> tuple[dict, dict]:
    sequence = generate_sequence(synth, tmp_path / "seq", progress=False)
    config = PipelineConfig()
    # No moving objects in these presets, so no classifier is needed; ORB verifies tracks.
    config.run.classifier, config.frontend.descriptor, config.run.progress = "none", "orb", False
    report = run_sequence(sequence, tmp_path / "run", config)
    return report, score_run(tmp_path / "run" / "trajectory.txt", open_euroc(sequence).groundtruth)


def test_static_street_walk_ate(tmp_path):
    synth = SynthConfig("static", seed=2, duration_s=8.0, static_start_s=1.0, cityscapes_every=0)
    report, score = _run(tmp_path, synth)
    assert report["backend"]["init_mode"] == "static" and report["backend"]["resets"] == 0
    assert report["poses_written"] >= 150
    # measured 0.086 m over a 9.0 m walk
    assert score["se3"]["ate_rmse_m"] < 0.18
    assert score["se3"]["path_length_m"] == pytest.approx(9.0, abs=0.5)


def test_loop_final_drift(tmp_path):
    # The ring street (155 m) in 20 s at a 10 Hz camera keeps the test short; the 90 s loop is in the benchmark.
    synth = SynthConfig("loop", seed=3, duration_s=20.0, static_start_s=1.0, camera_rate_hz=10.0, cityscapes_every=0)
    report, score = _run(tmp_path, synth)
    assert report["backend"]["resets"] == 0
    drift_percent = 100 * score["se3"]["final_drift_m"] / score["se3"]["path_length_m"]
    assert score["se3"]["path_length_m"] > 140
    assert drift_percent < 4.0  # measured 1.9 %

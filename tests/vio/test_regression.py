"""Regression of the whole pipeline on synthetic sequences with exact truth: accuracy bounds that must hold.

Each case synthesises its own short sequence (seeded), runs `vio.pipeline.frame_loop.run_sequence` and scores the
written trajectory. Bounds sit well above what each seeded case gives, so run-to-run swings pass and a real regression
trips them; docs/results.md lists what they give.
"""

from pathlib import Path

import numpy as np
import pytest

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.synthetic.motion import STATIC_START_RAMP_S
from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.config import PipelineConfig
from mdvio.vio.pipeline.frame_loop import run_sequence
from mdvio.vio.report.run_report import RunReport, Score
from mdvio.vio.report.scoring import score_run

pytestmark = pytest.mark.slow  # the second CI tier: minutes of training or whole runs


def _run(
    tmp_path: Path, synth: SynthConfig, classifier: str = "none", motion_filter: bool = True
) -> tuple[RunReport, Score]:
    sequence = tmp_path / "seq"
    if not (sequence / "mav0").exists():
        generate_sequence(synth, sequence, progress=False)
    config = PipelineConfig()
    config.frontend.classification.classifier, config.frontend.verification.descriptor = classifier, "orb"
    config.run.progress = False
    config.frontend.filter.motion_filter = motion_filter
    out = tmp_path / f"run_{classifier}_{motion_filter}"
    report = run_sequence(sequence, out, config)
    return report, score_run(out / "trajectory.txt", open_euroc(sequence).groundtruth)


def test_motion_filter_stops_the_crowd_dragging_the_pose(tmp_path):
    # Dynamic street: a stop-and-go queue and crowds walking the camera's way; the label oracle classifies.
    synth = SynthConfig("dynamic", seed=5, duration_s=12.0, static_start_s=1.0, camera_rate_hz=10.0, cityscapes_every=0)
    report_on, on = _run(tmp_path, synth, "oracle", motion_filter=True)
    report_off, off = _run(tmp_path, synth, "oracle", motion_filter=False)
    assert report_on.frontend.filter_dropped["moving"] > 1000
    # a 12 s walk: several times this seed's error, so a regression trips it (bench/bench_pipeline.py runs 60 s)
    assert on.se3.ate_rmse_m < 0.15
    # The paper's claim as a margin: with the filter, at most a third of the error. Not more: the backend's Huber
    # landmarks shed part of what the crowd does on their own (`vio ablate`, variants mdnet-on,mdnet-off, at 60 s).
    assert on.se3.ate_rmse_m < off.se3.ate_rmse_m / 3


def test_static_street_walk_ate(tmp_path):
    synth = SynthConfig("static", seed=2, duration_s=8.0, static_start_s=1.0, cityscapes_every=0)
    report, score = _run(tmp_path, synth)
    assert report.backend.init_mode == "static" and report.backend.resets == 0
    assert report.poses_written >= 150
    # 2 % of a 9 m walk with nothing moving: several times what it gives, so a regression trips it
    assert score.se3.ate_rmse_m < 0.18
    assert score.se3.path_length_m == pytest.approx(9.0, abs=0.5)


def test_loop_final_drift(tmp_path):
    # The ring street (155 m) in 20 s at a 10 Hz camera keeps the test short; the 90 s loop is in the benchmark.
    synth = SynthConfig("loop", seed=3, duration_s=20.0, static_start_s=1.0, camera_rate_hz=10.0, cityscapes_every=0)
    report, score = _run(tmp_path, synth)
    assert report.backend.resets == 0
    drift_percent = 100 * score.se3.final_drift_m / score.se3.path_length_m
    assert score.se3.path_length_m > 140
    # far above the 1 % target, for 20 s at 10 Hz; bench/bench_pipeline.py --preset loop --duration 90 measures it
    assert drift_percent < 4.0


def test_a_car_at_a_light_stays_put(tmp_path):
    # A car stops for 7 s with traffic in view. When it drives off, the window slides against the poses it already
    # gave out (its absolute position is held by the marginal alone) unless the still oldest keyframe is held
    # (`backend.priors.oldest_still_pos_sigma_m`; at 0 this drifts twice the bound).
    start, still = 4.0, 7.0
    synth = SynthConfig(
        "dynamic", seed=1, duration_s=16.0, static_start_s=1.0, motion="car", stops=((start, still),),
        cityscapes_every=0,
    )  # fmt: skip
    report, _ = _run(tmp_path, synth, "oracle")
    assert report.status == "ok" and report.backend.resets == 0
    smoothed = read_trajectory(tmp_path / "run_oracle_True" / "trajectory_smoothed.txt", "tum")
    t0 = open_euroc(tmp_path / "seq").groundtruth.t_ns[0] * 1e-9
    a = t0 + start + STATIC_START_RAMP_S
    inside = (smoothed.t_s >= a) & (smoothed.t_s <= a + still)
    drift_m = np.linalg.norm(smoothed.p[inside] - smoothed.p[inside][0], axis=1).max()
    # about twice what this seed gives; `python bench/bench_hard_motion.py --cases stops` runs 60 s streets
    assert drift_m < 0.005

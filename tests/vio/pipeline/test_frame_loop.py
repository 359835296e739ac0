"""The image pipeline end to end on a short synthetic street sequence (label oracle, ORB verification)."""

import json
import shutil

import jsonschema
import numpy as np
import pytest

from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.config import PipelineConfig
from mdvio.vio.pipeline.frame_loop import run_sequence
from mdvio.vio.report.run_report import read_report, report_schema


@pytest.fixture
def dynamic_seq(synthetic_dynamic_3s):
    return synthetic_dynamic_3s


def _config(**run) -> PipelineConfig:
    config = PipelineConfig()
    config.frontend.classification.classifier = "oracle"
    config.run.progress = False
    config.frontend.verification.descriptor = "orb"
    for key, value in run.items():
        setattr(config.run, key, value)
    return config


def test_run_writes_poses_and_a_full_report(dynamic_seq, tmp_path):
    report = run_sequence(dynamic_seq, tmp_path, _config())
    saved = json.loads((tmp_path / "report.json").read_text())
    assert saved["status"] == "ok" and saved["frames_processed"] == saved["frames"] == 61
    traj = read_trajectory(tmp_path / "trajectory.txt")
    assert len(traj) == report.poses_written > 0
    assert np.all(np.diff(traj.t_s) > 0)
    assert {"decode", "mdnet", "fast", "tracking", "ransac", "backend"} <= set(saved["stages_ms"])
    for stage in ("decode", "fast", "tracking", "backend"):  # work on every frame (the oracle's mdnet stage may not)
        assert saved["stages_ms"][stage]["median_ms"] > 0
    # the real-time factor is the sequence's length over the run's wall time (written a moment later)
    assert saved["realtime_factor"] == pytest.approx(saved["sequence_duration_s"] / saved["wall_s"], rel=0.1)
    # CPU per process: the backend's child did the smoother's work, the pipeline's process the rest
    assert saved["cpu_s"]["backend"] > 0 and saved["cpu_s"]["pipeline"] > 0
    assert saved["backend"]["init_mode"] in ("static", "moving")
    # The oracle sees the moving objects of the dynamic preset: the filter drops corners on them.
    assert saved["frontend"]["filter_dropped"]["moving"] > 0
    assert "motion_belief" not in saved["backend"]
    # the file is what its schema (docs/report.schema.json) says, and reads back as the report the run returned
    jsonschema.validate(saved, report_schema())
    assert read_report((tmp_path / "report.json").read_text()) == report


def test_with_motion_evidence_the_belief_decides_what_moves(dynamic_seq, tmp_path):
    config = _config()
    config.frontend.filter.motion_evidence = True
    report = run_sequence(dynamic_seq, tmp_path, config)
    # the frontend drops no corner as moving; the belief holds out the ones that look moving (parked cars too)
    # until their geometry lets them in, and evicts those whose geometry moves
    frontend, belief = report.frontend, report.backend.motion_belief
    assert frontend.filter_dropped["moving"] == 0
    assert belief["evicted"] + belief["admitted_on_evidence"] > 0
    assert 0 < frontend.tracks_used_per_frame_mean < frontend.tracks_per_frame_mean
    assert 0.5 < frontend.ransac_inlier_ratio_mean <= 1.0


def test_undecodable_and_missing_images_are_counted(dynamic_seq, tmp_path):
    seq = tmp_path / "broken"
    shutil.copytree(dynamic_seq, seq)
    images = sorted((seq / "mav0" / "cam0" / "data").glob("*.png"))
    images[20].write_bytes(b"not a png")
    images[30].unlink()
    report = run_sequence(seq, tmp_path / "out", _config(max_frames=40))
    assert report.status == "ok"
    assert report.undecodable_images == 1
    assert report.reader_warnings == {"cam0.missing_image": 1}
    assert report.frames == 40 and report.frames_processed == 39  # the missing one is never listed

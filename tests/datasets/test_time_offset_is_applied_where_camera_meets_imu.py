"""A camera stamped 15 ms behind the IMU (`vio synth --time-offset 0.015`) tracks as well as an offset-free one when
the calibration states the offset, and clearly worse when it does not, and that run says so (vision and IMU
disagree: it ends `diverged`, exit 3); report.json states the offset used. With the online estimate on, the run
finds the offset itself, and `vio calib --estimate` writes it into a calibration that `vio run` reads back."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.vio.cli import main
from mdvio.vio.report.scoring import score_run

ORACLE = ["--classifier", "oracle", "--descriptor", "orb", "--quiet"]
SYNTH = ["synth", "--duration", "8", "--seed", "3", "--cityscapes-every", "0", "--no-progress"]


def _ate(sequence, out, *flags, exit_code: int = 0) -> tuple[float, dict]:
    assert main(["run", "--sequence", str(sequence), "--out", str(out), *ORACLE, *flags]) == exit_code
    report = json.loads((out / "report.json").read_text())
    score = score_run(out / "trajectory.txt", open_euroc(sequence).groundtruth)  # a diverged run's too
    return score.se3.ate_rmse_m, report


@pytest.fixture(scope="module")
def sequences(tmp_path_factory):
    """An offset-free sequence `s0`, the same with a 15 ms offset its calibration states (`s15`), and with a
    calibration that says 0 (`s15_blind`)."""
    root = tmp_path_factory.mktemp("offset")
    assert main([*SYNTH, "--out", str(root / "s0")]) == 0
    assert main([*SYNTH, "--out", str(root / "s15"), "--time-offset", "0.015"]) == 0
    blind = ["--time-offset", "0.015", "--stated-time-offset", "0"]
    assert main([*SYNTH, "--out", str(root / "s15_blind"), *blind]) == 0
    return root


@pytest.mark.slow
def test_time_offset_in_the_calibration_recovers_the_offset_free_accuracy(sequences, tmp_path):
    for name in ("s0", "s15"):
        (tmp_path / name).symlink_to(sequences / name)
    stamps0 = np.loadtxt(tmp_path / "s0/mav0/cam0/data.csv", delimiter=",", usecols=0, dtype=np.int64)
    stamps15 = np.loadtxt(tmp_path / "s15/mav0/cam0/data.csv", delimiter=",", usecols=0, dtype=np.int64)
    np.testing.assert_array_equal(stamps0 - stamps15, 15_000_000)  # the camera clock is behind: t_imu = t_cam + S

    free, _ = _ate(tmp_path / "s0", tmp_path / "r0")
    known, report = _ate(tmp_path / "s15", tmp_path / "r15")  # cam0/sensor.yaml states the offset
    assert report["timeshift_cam_imu_s"] == 0.015
    assert known == pytest.approx(free, rel=0.10)

    assert main(["calib", "--from", "euroc", str(tmp_path / "s15"), "--to", "kalibr", str(tmp_path / "k")]) == 0
    camchain = tmp_path / "k" / "camchain-imucam.yaml"
    camchain.write_text(camchain.read_text().replace("timeshift_cam_imu: 0.015", "timeshift_cam_imu: 0.0"))
    unknown, report = _ate(tmp_path / "s15", tmp_path / "r15_unknown", "--calib", str(camchain), exit_code=3)
    assert report["timeshift_cam_imu_s"] == 0.0
    assert unknown > 2 * free
    # the run said so within seconds of its start, and to its end; the right calibration's runs were never flagged
    assert report["status"] == "diverged" and "time offset" in report["failure_reason"]
    assert report["backend"]["inconsistent"][0][0] < 4.0 and report["backend"]["inconsistent_at_end"]
    for consistent in ("r0", "r15"):
        backend = json.loads((tmp_path / consistent / "report.json").read_text())["backend"]
        assert backend["inconsistent"] == [] and backend["rotation_innovation_deg_median"] < 0.1


@pytest.mark.slow
def test_the_online_estimate_finds_the_offset_and_vio_calib_writes_it_back(sequences, tmp_path):
    known, _ = _ate(sequences / "s15", tmp_path / "known")
    found, report = _ate(sequences / "s15_blind", tmp_path / "online", "--estimate-time-offset", "on")
    cal = report["calibration"]
    assert report["timeshift_cam_imu_s"] == 0.0 and cal["prior_time_offset_s"] == 0.0
    assert cal["time_offset_s"] == pytest.approx(0.015, abs=1e-3)
    assert cal["time_offset_sigma_s"] < 1e-3
    # a run's ATE moves by tens of percent with a 0.2 ms change of its stamps (docs/results.md): the bound says
    # "about the known offset's accuracy", where leaving the offset out costs 10x
    assert report["status"] == "ok" and found < 2.0 * known
    # the estimate written into Kalibr files, and a run with them uses it (and finds nothing more to correct)
    estimate = ["--estimate", str(tmp_path / "online" / "report.json")]
    assert (
        main(
            ["calib", "--from", "euroc", str(sequences / "s15_blind"), "--to", "kalibr", str(tmp_path / "k"), *estimate]
        )
        == 0
    )
    _, rerun = _ate(
        sequences / "s15_blind", tmp_path / "rerun", "--calib", str(tmp_path / "k" / "camchain-imucam.yaml")
    )
    assert rerun["timeshift_cam_imu_s"] == pytest.approx(cal["time_offset_s"], abs=1e-9)

"""`vio calib` converts the real excerpt's EuRoC calibration to Kalibr files and back without losing a value, and
a run with the Kalibr files (`--calib`, `--imu-calib`) is the folder's own run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mdvio.calib.convert import read_euroc_calibration, read_kalibr_calibration
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.cli import main
from tests.helpers import shared_path

FAST = ["--classifier", "none", "--descriptor", "orb", "--quiet", "--max-frames", "30"]


def _same_sensors(a, b) -> None:
    assert len(a.cameras) == len(b.cameras) == 2
    for cam_a, cam_b in zip(a.cameras, b.cameras, strict=True):
        np.testing.assert_allclose(cam_a.T_B_C, cam_b.T_B_C, atol=1e-13, rtol=0)  # T_cam_imu is the inverse
        np.testing.assert_array_equal(cam_a.camera.intrinsics, cam_b.camera.intrinsics)
        np.testing.assert_array_equal(cam_a.camera.dist, cam_b.camera.dist)
        assert (cam_a.camera.width, cam_a.rate_hz, cam_a.timeshift_cam_imu_s) == (
            cam_b.camera.width, cam_b.rate_hz, cam_b.timeshift_cam_imu_s,
        )  # fmt: skip
    assert a.imu.noise == b.imu.noise
    np.testing.assert_array_equal(a.imu.T_B_I, b.imu.T_B_I)


def test_euroc_to_kalibr_and_back_keeps_every_value(tmp_path):
    folder = shared_path("euroc_v101_micro")
    assert main(["calib", "--from", "euroc", str(folder), "--to", "kalibr", str(tmp_path / "kalibr")]) == 0
    assert main(["calib", "--from", "kalibr", str(tmp_path / "kalibr"), "--to", "euroc", str(tmp_path / "back")]) == 0
    original = read_euroc_calibration(folder)
    _same_sensors(original, read_kalibr_calibration(tmp_path / "kalibr"))
    _same_sensors(original, read_euroc_calibration(tmp_path / "back"))


def test_calib_refuses_to_overwrite_and_unknown_formats(tmp_path, capsys):
    folder = str(shared_path("euroc_v101_micro"))
    assert main(["calib", "--from", "euroc", folder, "--to", "kalibr", str(tmp_path)]) == 0
    assert main(["calib", "--from", "euroc", folder, "--to", "kalibr", str(tmp_path)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(["calib", "--from", "euroc", folder, "--to", "kalibr", str(tmp_path), "--overwrite"]) == 0
    assert main(["calib", "--from", "vins", folder, "--to", "kalibr", str(tmp_path)]) == 2
    assert "euroc, kalibr" in capsys.readouterr().err


@pytest.mark.slow
def test_run_with_the_kalibr_files_is_the_folders_run(tmp_path):
    folder = str(shared_path("euroc_v101_micro"))
    assert main(["calib", "--from", "euroc", folder, "--to", "kalibr", str(tmp_path / "k")]) == 0
    assert main(["run", "--sequence", folder, "--out", str(tmp_path / "plain"), *FAST]) == 0
    calib = ["--calib", str(tmp_path / "k" / "camchain-imucam.yaml"), "--imu-calib", str(tmp_path / "k" / "imu.yaml")]
    assert main(["run", "--sequence", folder, "--out", str(tmp_path / "kalibr"), *calib, *FAST]) == 0
    plain = read_trajectory(tmp_path / "plain" / "trajectory.txt", "tum")
    kalibr = read_trajectory(tmp_path / "kalibr" / "trajectory.txt", "tum")
    np.testing.assert_array_equal(plain.t_s, kalibr.t_s)
    np.testing.assert_allclose(kalibr.p, plain.p, atol=1e-6, rtol=0)


def _report_with(tmp_path, calibration) -> str:
    from mdvio.json_record import to_json
    from mdvio.vio.report.run_report import RunReport

    path = tmp_path / "report.json"
    path.write_text(json.dumps(to_json(RunReport(sequence="s", frames=1, calibration=calibration))))
    return str(path)


def test_calib_writes_an_online_estimate_and_keeps_the_rig(tmp_path, capsys):
    from mdvio.backend.report import CalibrationReport
    from mdvio.calib.transform import extrinsic_error_T

    folder = shared_path("euroc_v101_micro")
    original = read_euroc_calibration(folder)
    T_new = original.cameras[0].T_B_C @ extrinsic_error_T((0.5, -0.3, 0.2))
    estimate = CalibrationReport(
        time_offset_estimated=True,
        extrinsic_rotation_estimated=True,
        prior_time_offset_s=0.0,
        time_offset_s=-0.0123,
        time_offset_sigma_s=0.0004,
        rotation_correction_deg=[0.5, -0.3, 0.2],
        rotation_sigma_deg=[0.1, 0.1, 0.1],
        T_B_C=T_new.tolist(),
        rotation_pairs=100,
        excited_share=0.9,
        beyond_prior=[],
        history=[],
    )
    report = _report_with(tmp_path, estimate)
    assert (
        main(["calib", "--from", "euroc", str(folder), "--to", "kalibr", str(tmp_path / "k"), "--estimate", report])
        == 0
    )
    assert "timeshift_cam_imu -0.012300 s" in capsys.readouterr().out
    written = read_kalibr_calibration(tmp_path / "k")
    assert [c.timeshift_cam_imu_s for c in written.cameras] == [-0.0123, -0.0123]
    np.testing.assert_allclose(written.cameras[0].T_B_C, T_new, atol=1e-12)
    # the right camera moved with the left: the stereo baseline is the original's
    baseline = np.linalg.inv(original.cameras[0].T_B_C) @ original.cameras[1].T_B_C
    np.testing.assert_allclose(np.linalg.inv(written.cameras[0].T_B_C) @ written.cameras[1].T_B_C, baseline, atol=1e-12)


def test_calib_refuses_a_report_without_an_estimate(tmp_path, capsys):
    folder = str(shared_path("euroc_v101_micro"))
    report = _report_with(tmp_path, None)
    assert main(["calib", "--from", "euroc", folder, "--to", "kalibr", str(tmp_path / "k"), "--estimate", report]) == 2
    assert "estimated no calibration" in capsys.readouterr().err
    missing = str(tmp_path / "nope.json")
    assert main(["calib", "--from", "euroc", folder, "--to", "kalibr", str(tmp_path / "k"), "--estimate", missing]) == 2
    assert not (tmp_path / "k").exists()

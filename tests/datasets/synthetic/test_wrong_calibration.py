"""`vio synth --stated-time-offset / --extrinsic-error`: cam0/sensor.yaml is wrong by exactly the asked amount, and
every other file (images, stamps, IMU, ground truth) is byte for byte the run without the flag."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from mdvio.calib.euroc_defaults import EUROC_T_B_C0
from mdvio.calib.euroc_yaml import read_euroc_camera_yaml
from mdvio.calib.transform import extrinsic_error_T, inv_T, make_T
from mdvio.datasets.synthetic.sequence import DEFAULT_T0_NS
from mdvio.vio.cli import main
from mdvio.vio.commands.synth import parse_extrinsic_error
from tests.helpers import axis_rotation

SYNTH = ["synth", "--seed", "4", "--duration", "0.1", "--cityscapes-every", "0", "--no-progress"]
CAM_YAML = "mav0/cam0/sensor.yaml"
ERROR = (1.0, -2.0, 3.0, 0.01, -0.02, 0.03)  # roll, pitch, yaw (deg), x, y, z (m)


def _synth(out: Path, *extra: str) -> Path:
    assert main([*SYNTH, "--time-offset", "0.015", "--out", str(out), *extra]) == 0
    return out


def _digests(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def true_calibration(tmp_path_factory) -> Path:
    return _synth(tmp_path_factory.mktemp("true"))


@pytest.fixture(scope="module")
def stated_offset_zero(tmp_path_factory) -> Path:
    return _synth(tmp_path_factory.mktemp("offset"), "--stated-time-offset", "0")


@pytest.fixture(scope="module")
def extrinsic_error(tmp_path_factory) -> Path:
    return _synth(tmp_path_factory.mktemp("extrinsic"), "--extrinsic-error", ",".join(str(v) for v in ERROR))


def _assert_only_the_camera_yaml_differs(true: Path, wrong: Path) -> None:
    a, b = _digests(true), _digests(wrong)
    assert sorted(a) == sorted(b)
    frames = sorted(k for k in a if k.startswith("mav0/cam0/data/"))
    # the 15 ms true offset is still applied to the camera stamps
    assert len(frames) == 3 and frames[0] == f"mav0/cam0/data/{DEFAULT_T0_NS - 15_000_000}.png"
    for key in (frames[0], frames[-1], "mav0/imu0/data.csv", "mav0/cam0/data.csv", "groundtruth.txt"):
        assert (wrong / key).read_bytes() == (true / key).read_bytes(), key
    assert sorted(k for k in a if a[k] != b[k]) == [CAM_YAML]


def test_stated_time_offset_is_the_one_the_yaml_states_and_nothing_else_changes(true_calibration, stated_offset_zero):
    true_cam = read_euroc_camera_yaml(true_calibration / CAM_YAML)
    stated_cam = read_euroc_camera_yaml(stated_offset_zero / CAM_YAML)
    assert true_cam.timeshift_cam_imu_s == 0.015 and stated_cam.timeshift_cam_imu_s == 0.0
    np.testing.assert_array_equal(stated_cam.T_B_C, EUROC_T_B_C0)
    _assert_only_the_camera_yaml_differs(true_calibration, stated_offset_zero)


def test_extrinsic_error_is_stated_exactly_in_the_camera_frame(true_calibration, extrinsic_error):
    stated_cam = read_euroc_camera_yaml(extrinsic_error / CAM_YAML)
    assert stated_cam.timeshift_cam_imu_s == 0.015  # the offset stays the true one
    np.testing.assert_array_equal(read_euroc_camera_yaml(true_calibration / CAM_YAML).T_B_C, EUROC_T_B_C0)
    np.testing.assert_array_equal(stated_cam.T_B_C, EUROC_T_B_C0 @ extrinsic_error_T(ERROR))  # exact round trip
    # the stated camera relative to the true one, written out: Rz(yaw) Ry(pitch) Rx(roll), shift in camera axes
    roll, pitch, yaw, *t_err = ERROR
    R_err = axis_rotation("z", yaw) @ axis_rotation("y", pitch) @ axis_rotation("x", roll)
    np.testing.assert_allclose(inv_T(EUROC_T_B_C0) @ stated_cam.T_B_C, make_T(R_err, t_err), atol=1e-12)
    _assert_only_the_camera_yaml_differs(true_calibration, extrinsic_error)


@pytest.mark.parametrize(
    ("extra", "flag"),
    [
        (["--stated-time-offset", "2"], "--stated-time-offset"),
        (["--stated-time-offset", "nan"], "--stated-time-offset"),
        (["--stated-time-offset", "inf"], "--stated-time-offset"),
        (["--extrinsic-error", "1,2"], "--extrinsic-error"),
        (["--extrinsic-error", "1,2,3,4"], "--extrinsic-error"),
        (["--extrinsic-error", "1,2,3,0,0,0,0"], "--extrinsic-error"),
        (["--extrinsic-error", "1,,3"], "--extrinsic-error"),
        (["--extrinsic-error", "1,2,yaw"], "--extrinsic-error"),
        (["--extrinsic-error", "nan,0,0"], "--extrinsic-error"),
        (["--extrinsic-error", "0,0,1e400"], "--extrinsic-error"),
        (["--extrinsic-error=-45.5,0,0"], "--extrinsic-error"),
        (["--extrinsic-error", "0,0,0,0,0,1.5"], "--extrinsic-error"),
    ],
)
def test_bad_values_exit_2_with_one_line_naming_the_flag(tmp_path, capsys, extra, flag) -> None:
    out = tmp_path / "new"
    assert main(["synth", "--out", str(out), "--duration", "0.1", "--no-progress", *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and flag in err, err
    assert not out.exists()  # refused before anything is written


def test_the_limits_themselves_are_accepted() -> None:
    # the edges of the ranges are valid: the checks refuse only what is beyond them
    assert parse_extrinsic_error("-45,45,0,-1,1,0") == (-45.0, 45.0, 0.0, -1.0, 1.0, 0.0)
    assert parse_extrinsic_error("0.5,0,-0.25") == (0.5, 0.0, -0.25)

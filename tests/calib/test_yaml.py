"""EuRoC sensor.yaml and Kalibr camchain/imu YAML: the real file, write -> read round trips, clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from mdvio.calib.camera import make_camera
from mdvio.calib.euroc_defaults import (
    EUROC_CAM0_INTRINSICS,
    EUROC_CAM0_RADTAN,
    EUROC_CAM0_RESOLUTION,
    EUROC_IMU_NOISE,
    EUROC_T_B_C0,
)
from mdvio.calib.euroc_yaml import (
    read_euroc_camera_yaml,
    read_euroc_imu_yaml,
    write_euroc_camera_yaml,
    write_euroc_imu_yaml,
)
from mdvio.calib.imu_noise import ImuNoise
from mdvio.calib.kalibr_yaml import read_kalibr_camchain, read_kalibr_imu, write_kalibr_camchain, write_kalibr_imu
from mdvio.calib.sensors import CameraSensor, ImuSensor
from mdvio.calib.transform import inv_T, make_T
from mdvio.errors import InputError
from tests.helpers import shared_path


def random_T(rng: np.random.Generator) -> np.ndarray:
    return make_T(Rotation.random(random_state=rng.integers(1 << 31)).as_matrix(), rng.normal(0.0, 0.1, 3))


def fisheye_sensor(rng: np.random.Generator) -> CameraSensor:
    camera = make_camera("equidistant", (190.5, 190.25, 254.75, 256.125), rng.normal(0, 1e-3, 4), (512, 512))
    return CameraSensor(camera, random_T(rng), rate_hz=20.0, timeshift_cam_imu_s=-0.0023, name="cam1")


def euroc_sensor() -> CameraSensor:
    camera = make_camera("radtan", EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION)
    return CameraSensor(camera, EUROC_T_B_C0, rate_hz=20.0, name="cam0")


def assert_same_camera(a: CameraSensor, b: CameraSensor, T_tol: float = 0.0) -> None:
    assert type(a.camera) is type(b.camera)
    assert a.camera.resolution == b.camera.resolution
    assert a.camera.intrinsics == b.camera.intrinsics
    np.testing.assert_array_equal(a.camera.dist, b.camera.dist)
    np.testing.assert_allclose(a.T_B_C, b.T_B_C, atol=T_tol, rtol=0)
    assert (a.rate_hz, a.timeshift_cam_imu_s, a.name) == (b.rate_hz, b.timeshift_cam_imu_s, b.name)


def test_real_euroc_camera_yaml():
    sensor = read_euroc_camera_yaml(shared_path("euroc_v101_micro", "mav0", "cam0", "sensor.yaml"))
    assert_same_camera(sensor, euroc_sensor())
    assert sensor.camera.euroc_name == "radial-tangential"


def test_real_euroc_imu_yaml():
    sensor = read_euroc_imu_yaml(shared_path("euroc_v101_micro", "mav0", "imu0", "sensor.yaml"))
    assert sensor.noise == EUROC_IMU_NOISE
    np.testing.assert_array_equal(sensor.T_B_I, np.eye(4))
    assert sensor.name == "imu0"


@pytest.mark.parametrize("make", [lambda rng: euroc_sensor(), fisheye_sensor])
def test_euroc_camera_round_trip(make, rng, tmp_path: Path):
    sensor = make(rng)
    path = tmp_path / sensor.name / "sensor.yaml"
    path.parent.mkdir()
    write_euroc_camera_yaml(path, sensor)
    assert path.read_text().startswith("%YAML:1.0\n")
    assert_same_camera(read_euroc_camera_yaml(path), sensor)


def test_euroc_imu_round_trip(rng, tmp_path: Path):
    noise = ImuNoise(1.1e-4, 2.2e-5, 3.3e-3, 4.4e-4, rate_hz=400.0, gravity=9.80665)
    sensor = ImuSensor(noise, random_T(rng), name="imu0")
    path = tmp_path / "imu0" / "sensor.yaml"
    path.parent.mkdir()
    write_euroc_imu_yaml(path, sensor)
    back = read_euroc_imu_yaml(path)
    assert back.noise == noise
    np.testing.assert_array_equal(back.T_B_I, sensor.T_B_I)


def test_kalibr_camchain_round_trip(rng, tmp_path: Path):
    sensors = [euroc_sensor(), fisheye_sensor(rng)]
    path = tmp_path / "camchain-imucam.yaml"
    write_kalibr_camchain(path, sensors)
    back = read_kalibr_camchain(path)
    assert len(back) == 2
    for a, b in zip(back, sensors, strict=True):
        # T_B_C -> T_cam_imu -> T_B_C recomputes -R^T t, and EuRoC's R is orthonormal only to ~1e-12
        assert_same_camera(a, b, T_tol=1e-12)


def test_kalibr_T_cam_imu_is_T_C_B(tmp_path: Path):
    path = tmp_path / "camchain.yaml"
    write_kalibr_camchain(path, [euroc_sensor()])

    T_cam_imu = np.array(yaml.safe_load(path.read_text())["cam0"]["T_cam_imu"])
    np.testing.assert_allclose(T_cam_imu, inv_T(EUROC_T_B_C0), atol=1e-15)
    np.testing.assert_allclose(T_cam_imu @ EUROC_T_B_C0, np.eye(4), atol=1e-12)


def test_real_kalibr_camchain_text(tmp_path: Path):
    # a camchain as Kalibr prints it (EuRoC's own Kalibr result for V1_01: no rate, 8-digit numbers)
    path = tmp_path / "camchain.yaml"
    path.write_text(
        "cam0:\n  cam_overlaps: [1]\n  camera_model: pinhole\n"
        "  distortion_coeffs: [-0.27695497, 0.06712482, 0.00087538, 0.00011556]\n"
        "  distortion_model: radtan\n  intrinsics: [461.629, 460.152, 362.680, 246.049]\n"
        "  resolution: [752, 480]\n  rostopic: /cam0/image_raw\n  timeshift_cam_imu: 0.0012\n"
        "  T_cam_imu:\n"
        "  - [0.01779318, 0.99967549, -0.01822936, 0.07008565]\n"
        "  - [-0.9998017, 0.01795239, 0.00860714, -0.01771023]\n"
        "  - [0.00893160, 0.01807260, 0.99979678, 0.00399246]\n"
        "  - [0.0, 0.0, 0.0, 1.0]\n"
    )
    (sensor,) = read_kalibr_camchain(path, default_rate_hz=30.0)
    assert sensor.rate_hz == 30.0 and sensor.timeshift_cam_imu_s == 0.0012
    assert sensor.camera.intrinsics == (461.629, 460.152, 362.680, 246.049)
    T_cam_imu = np.array(
        [
            [0.01779318, 0.99967549, -0.01822936, 0.07008565],
            [-0.9998017, 0.01795239, 0.00860714, -0.01771023],
            [0.00893160, 0.01807260, 0.99979678, 0.00399246],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    np.testing.assert_allclose(sensor.T_B_C @ T_cam_imu, np.eye(4), atol=1e-6)  # 8 printed digits


def test_kalibr_imu_round_trip(rng, tmp_path: Path):
    sensor = ImuSensor(EUROC_IMU_NOISE, random_T(rng), name="imu0")
    path = tmp_path / "imu.yaml"
    write_kalibr_imu(path, sensor)
    back = read_kalibr_imu(path)
    assert back.noise == sensor.noise and back.name == "imu0"
    np.testing.assert_allclose(back.T_B_I, sensor.T_B_I, atol=1e-14)


def test_kalibr_imu_chain_block(tmp_path: Path):
    path = tmp_path / "imu.yaml"
    path.write_text(  # the nested layout of Kalibr's results and OpenVINS' kalibr_imu_chain.yaml
        "imu0:\n  T_i_b:\n  - [1.0, 0.0, 0.0, 0.5]\n  - [0.0, 1.0, 0.0, 0.0]\n  - [0.0, 0.0, 1.0, 0.0]\n"
        "  - [0.0, 0.0, 0.0, 1.0]\n  accelerometer_noise_density: 0.0028\n  accelerometer_random_walk: 0.00086\n"
        "  gyroscope_noise_density: 0.00016\n  gyroscope_random_walk: 2.2e-05\n  rostopic: /imu0\n"
        "  update_rate: 200.0\n"
    )
    sensor = read_kalibr_imu(path)
    assert sensor.noise.accel_noise_density == 0.0028 and sensor.rate_hz == 200.0
    np.testing.assert_array_equal(sensor.T_B_I[:3, 3], [-0.5, 0.0, 0.0])


def write_real_cam0(tmp_path: Path) -> Path:
    path = tmp_path / "cam0" / "sensor.yaml"
    path.parent.mkdir()
    write_euroc_camera_yaml(path, euroc_sensor())
    return path


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("rate_hz: 20\n", "", "rate_hz"),
        ("intrinsics: [458.654, 457.296, 367.215, 248.375]", "intrinsics: [458.654, 457.296, 367.215]", "intrinsics"),
        ("distortion_model: radial-tangential", "distortion_model: omni", "distortion_model"),
        ("  rows: 4\n", "  rows: 3\n", "T_BS"),
        ("0.999557249008,", "1.999557249008,", "T_BS"),
        ("resolution: [752, 480]", "resolution: [752, abc]", "resolution"),
        ("resolution: [752, 480]", "resolution: [752.5, 480]", "resolution"),
        ("intrinsics: [458.654,", "intrinsics: [-458.654,", "intrinsics"),
        ("distortion_coefficients: [-0.28340811, ", "distortion_coefficients: [", "distortion_coefficients"),
        ("sensor_type: camera", "sensor_type: imu", "sensor_type"),
    ],
)
def test_euroc_camera_bad_field_names_file_and_field(old, new, field, tmp_path: Path):
    path = write_real_cam0(tmp_path)
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    with pytest.raises(InputError) as err:
        read_euroc_camera_yaml(path)
    assert str(path) in str(err.value) and f"'{field}'" in str(err.value)


def test_euroc_imu_missing_field(tmp_path: Path):
    path = tmp_path / "sensor.yaml"
    write_euroc_imu_yaml(path, ImuSensor(EUROC_IMU_NOISE))
    path.write_text(path.read_text().replace("gyroscope_random_walk", "gyroscope_randomwalk"))
    with pytest.raises(InputError, match=r"sensor\.yaml: missing field 'gyroscope_random_walk'"):
        read_euroc_imu_yaml(path)


def test_unreadable_files(tmp_path: Path):
    with pytest.raises(InputError, match="cannot read calibration file"):
        read_euroc_camera_yaml(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("%YAML:1.0\nintrinsics: [1, 2\n")
    with pytest.raises(InputError, match="not valid YAML"):
        read_euroc_camera_yaml(bad)
    bad.write_text("cam0: []\n")
    with pytest.raises(InputError, match="cam0: expected a mapping"):
        read_kalibr_camchain(bad)
    bad.write_text("imu0: {}\n")
    with pytest.raises(InputError, match="missing field 'cam0'"):
        read_kalibr_camchain(bad)

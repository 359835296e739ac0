"""Kalibr calibration files: `camchain.yaml` (cameras, `T_cam_imu`, `timeshift_cam_imu`) and `imu.yaml`.

Kalibr's `T_cam_imu` is `T_C_B` (body = IMU), the inverse of our `T_B_C`; `T_cn_cnm1` (camera n-1 -> camera n)
is written for Kalibr's tools but not read back, since every camera has its own `T_cam_imu`.
Kalibr has no camera rate: the writer adds a `rate_hz` key, and the reader falls back to `default_rate_hz`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mdvio.calib.camera import read_pinhole_camera
from mdvio.calib.euroc_defaults import EUROC_CAM0_RATE_HZ
from mdvio.calib.imu_noise import DEFAULT_GRAVITY, read_imu_noise
from mdvio.calib.sensors import CameraSensor, ImuSensor
from mdvio.calib.transform import inv_T, validate_T
from mdvio.calib.yaml_fields import (
    fmt_float,
    fmt_list,
    load_yaml,
    require,
    require_float,
    require_matrix,
)
from mdvio.errors import InputError


def _read_kalibr_camera(entry: object, where: str, name: str, default_rate_hz: float) -> CameraSensor:
    if not isinstance(entry, dict):
        raise InputError(f"{where}: expected a mapping of camera fields")
    camera = read_pinhole_camera(entry, where, "distortion_coeffs")
    T_C_B = validate_T(require_matrix(entry, "T_cam_imu", where), f"{where}: field 'T_cam_imu'")
    timeshift = require_float(entry, "timeshift_cam_imu", where) if "timeshift_cam_imu" in entry else 0.0
    rate_hz = require_float(entry, "rate_hz", where, positive=True) if "rate_hz" in entry else default_rate_hz
    return CameraSensor(camera, inv_T(T_C_B), rate_hz, timeshift_cam_imu_s=timeshift, name=name)


def read_kalibr_camchain(path: str | Path, default_rate_hz: float = EUROC_CAM0_RATE_HZ) -> list[CameraSensor]:
    """The cameras of a Kalibr `camchain.yaml` (or `camchain-imucam.yaml`), in `cam0, cam1, ...` order."""
    path = Path(path)
    doc = load_yaml(path)
    names = sorted((k for k in doc if k.startswith("cam") and k[3:].isdigit()), key=lambda k: int(k[3:]))
    if not names:
        raise InputError(f"{path}: missing field 'cam0' (no cameras in the chain)")
    return [_read_kalibr_camera(doc[name], f"{path}: {name}", name, default_rate_hz) for name in names]


def read_kalibr_camchain_topics(path: str | Path) -> list[str | None]:
    """The `rostopic` of each camera of a Kalibr camchain, in `cam0, cam1, ...` order (None where absent)."""
    path = Path(path)
    doc = load_yaml(path)
    names = sorted((k for k in doc if k.startswith("cam") and k[3:].isdigit()), key=lambda k: int(k[3:]))
    return [_topic_of(doc[name], f"{path}: {name}") for name in names]


def read_kalibr_imu_topic(path: str | Path) -> str | None:
    """The `rostopic` of a Kalibr `imu.yaml` (flat or an `imu0:` block), None where absent."""
    path = Path(path)
    doc = load_yaml(path)
    if "imu0" in doc and isinstance(doc["imu0"], dict):
        return _topic_of(doc["imu0"], f"{path}: imu0")
    return _topic_of(doc, str(path))


def _topic_of(entry: object, where: str) -> str | None:
    if not isinstance(entry, dict) or "rostopic" not in entry:
        return None
    topic = entry["rostopic"]
    if not isinstance(topic, str) or not topic.strip():
        raise InputError(f"{where}: field 'rostopic' must be a topic name, got {topic!r}")
    return topic.strip()


def _format_matrix_rows(T: np.ndarray, indent: str) -> str:
    return "".join(f"{indent}- {fmt_list(row)}\n" for row in np.asarray(T, dtype=float))


def write_kalibr_camchain(path: str | Path, sensors: list[CameraSensor]) -> None:
    """Write `sensors` as a Kalibr `camchain-imucam.yaml` (`cam0`, `cam1`, ... with `T_cam_imu` = `T_C_B`)."""
    blocks = []
    for index, sensor in enumerate(sensors):
        camera = sensor.camera
        block = f"cam{index}:\n  T_cam_imu:\n" + _format_matrix_rows(sensor.T_C_B, "  ")
        if index > 0:
            T_cn_cnm1 = sensor.T_C_B @ sensors[index - 1].T_B_C
            block += "  T_cn_cnm1:\n" + _format_matrix_rows(T_cn_cnm1, "  ")
        block += (
            f"  cam_overlaps: {[i for i in range(len(sensors)) if i != index]}\n"
            "  camera_model: pinhole\n"
            f"  distortion_coeffs: {fmt_list(camera.dist)}\n"
            f"  distortion_model: {camera.kalibr_name}\n"
            f"  intrinsics: {fmt_list(camera.intrinsics)}\n"
            f"  resolution: [{camera.width}, {camera.height}]\n"
            f"  rostopic: /{sensor.name}/image_raw\n"
            f"  timeshift_cam_imu: {fmt_float(sensor.timeshift_cam_imu_s)}\n"
            f"  rate_hz: {fmt_float(sensor.rate_hz)}\n"
        )
        blocks.append(block)
    Path(path).write_text("".join(blocks))


def read_kalibr_imu(path: str | Path) -> ImuSensor:
    """The IMU of a Kalibr `imu.yaml` (flat) or of an `imu0:` block in Kalibr's results `imu.yaml`.

    `T_i_b` (body -> IMU), when present, gives `T_B_I`; otherwise the IMU is the body.
    """
    path = Path(path)
    doc = load_yaml(path)
    where = str(path)
    if "imu0" in doc and isinstance(doc["imu0"], dict):
        doc, where = doc["imu0"], f"{path}: imu0"
    T_B_I = np.eye(4)
    if "T_i_b" in doc:
        T_B_I = inv_T(validate_T(require_matrix(doc, "T_i_b", where), f"{where}: field 'T_i_b'"))
    noise = read_imu_noise(doc, where, "update_rate")
    name = require(doc, "rostopic", where).strip("/").split("/")[0] if "rostopic" in doc else "imu0"
    return ImuSensor(noise=noise, T_B_I=T_B_I, name=name or "imu0")


def write_kalibr_imu(path: str | Path, sensor: ImuSensor) -> None:
    """Write `sensor` as a Kalibr `imu.yaml` (the flat input format `kalibr_calibrate_imu_camera --imu` takes)."""
    noise = sensor.noise
    text = (
        "#Accelerometers\n"
        f"accelerometer_noise_density: {fmt_float(noise.accel_noise_density)}  #Noise density (continuous-time)\n"
        f"accelerometer_random_walk: {fmt_float(noise.accel_random_walk)}  #Bias random walk\n\n"
        "#Gyroscopes\n"
        f"gyroscope_noise_density: {fmt_float(noise.gyro_noise_density)}  #Noise density (continuous-time)\n"
        f"gyroscope_random_walk: {fmt_float(noise.gyro_random_walk)}  #Bias random walk\n\n"
        f"rostopic: /{sensor.name}\n"
        f"update_rate: {fmt_float(noise.rate_hz)}  #Hz (for discretization of the values above)\n"
    )
    if not np.array_equal(sensor.T_B_I, np.eye(4)):
        text += "T_i_b:\n" + _format_matrix_rows(inv_T(sensor.T_B_I), "")
    if noise.gravity != DEFAULT_GRAVITY:
        text += f"gravity_magnitude: {fmt_float(noise.gravity)}  # m/s^2\n"
    Path(path).write_text(text)

"""EuRoC/ASL `sensor.yaml` files (`mav0/cam0/sensor.yaml`, `mav0/imu0/sensor.yaml`): read and write.

The files start with OpenCV's `%YAML:1.0`; `T_BS` is the sensor pose in the body frame (`T_B_S`).
EuRoC has no camera-IMU time offset; the writer adds Kalibr's `timeshift_cam_imu` only when it is non-zero.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from mdvio.calib.camera import read_pinhole_camera
from mdvio.calib.imu_noise import DEFAULT_GRAVITY, read_imu_noise
from mdvio.calib.sensors import CameraSensor, ImuSensor
from mdvio.calib.transform import validate_T
from mdvio.calib.yaml_fields import (
    fmt_float,
    fmt_list,
    load_yaml,
    require_float,
    require_matrix,
)
from mdvio.errors import InputError


def _check_sensor_type(doc: dict, expected: str, path: Path) -> None:
    sensor_type = doc.get("sensor_type")
    if sensor_type is not None and sensor_type != expected:
        raise InputError(f"{path}: field 'sensor_type' is {sensor_type!r}, expected {expected!r}")


def _read_T_BS(doc: dict, path: Path) -> np.ndarray:
    return validate_T(require_matrix(doc, "T_BS", path), f"{path}: field 'T_BS'")


def read_euroc_camera_yaml(path: str | Path, name: str | None = None) -> CameraSensor:
    """The camera of an EuRoC `camN/sensor.yaml`; `name` defaults to the folder name (`cam0`)."""
    path = Path(path)
    doc = load_yaml(path)
    _check_sensor_type(doc, "camera", path)
    camera = read_pinhole_camera(doc, path, "distortion_coefficients")
    timeshift = require_float(doc, "timeshift_cam_imu", path) if "timeshift_cam_imu" in doc else 0.0
    return CameraSensor(
        camera=camera,
        T_B_C=_read_T_BS(doc, path),
        rate_hz=require_float(doc, "rate_hz", path, positive=True),
        timeshift_cam_imu_s=timeshift,
        name=name or path.parent.name or "cam0",
    )


def _format_T_BS(T: np.ndarray) -> str:
    rows = [", ".join(fmt_float(v) for v in row) for row in np.asarray(T, dtype=float)]
    return "T_BS:\n  cols: 4\n  rows: 4\n  data: [" + ",\n         ".join(rows) + "]\n"


def _format_number(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else fmt_float(value)


def _yaml_text(text: str) -> str:
    """A one-line YAML scalar: plain where that reads back as the same text, double-quoted otherwise."""
    return text if re.fullmatch(r"[A-Za-z0-9_. /()+-]*", text) and text.strip() == text else json.dumps(text)


def write_euroc_camera_yaml(path: str | Path, sensor: CameraSensor, comment: str = "") -> None:
    """Write `sensor` as an EuRoC `camN/sensor.yaml` (the same layout and header as the real files)."""
    camera = sensor.camera
    text = (
        "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\n"
        f"comment: {_yaml_text(comment or sensor.name)}\n\n# Sensor extrinsics wrt. the body-frame.\n"
        + _format_T_BS(sensor.T_B_C)
        + "\n# Camera specific definitions.\n"
        f"rate_hz: {_format_number(sensor.rate_hz)}\n"
        f"resolution: [{camera.width}, {camera.height}]\n"
        "camera_model: pinhole\n"
        f"intrinsics: {fmt_list(camera.intrinsics)} #fu, fv, cu, cv\n"
        f"distortion_model: {camera.euroc_name}\n"
        f"distortion_coefficients: {fmt_list(camera.dist)}\n"
    )
    if sensor.timeshift_cam_imu_s != 0.0:
        text += f"timeshift_cam_imu: {fmt_float(sensor.timeshift_cam_imu_s)} # [s] t_imu = t_cam + shift (Kalibr)\n"
    Path(path).write_text(text)


def read_euroc_imu_yaml(path: str | Path, name: str | None = None) -> ImuSensor:
    """The IMU of an EuRoC `imu0/sensor.yaml` (noise densities, random walks, rate, `T_BS`)."""
    path = Path(path)
    doc = load_yaml(path)
    _check_sensor_type(doc, "imu", path)
    noise = read_imu_noise(doc, path, "rate_hz")
    return ImuSensor(noise=noise, T_B_I=_read_T_BS(doc, path), name=name or path.parent.name or "imu0")


def write_euroc_imu_yaml(path: str | Path, sensor: ImuSensor, comment: str = "") -> None:
    """Write `sensor` as an EuRoC `imu0/sensor.yaml`; gravity is added only when it is not the default."""
    noise = sensor.noise
    text = (
        "%YAML:1.0\n#Default imu sensor yaml file\nsensor_type: imu\n"
        f"comment: {_yaml_text(comment or sensor.name)}\n\n# Sensor extrinsics wrt. the body-frame.\n"
        + _format_T_BS(sensor.T_B_I)
        + f"rate_hz: {_format_number(noise.rate_hz)}\n\n"
        "# inertial sensor noise model parameters (static)\n"
        f"gyroscope_noise_density: {fmt_float(noise.gyro_noise_density)}     # [ rad / s / sqrt(Hz) ]\n"
        f"gyroscope_random_walk: {fmt_float(noise.gyro_random_walk)}       # [ rad / s^2 / sqrt(Hz) ]\n"
        f"accelerometer_noise_density: {fmt_float(noise.accel_noise_density)}  # [ m / s^2 / sqrt(Hz) ]\n"
        f"accelerometer_random_walk: {fmt_float(noise.accel_random_walk)}    # [ m / s^3 / sqrt(Hz) ]\n"
    )
    if noise.gravity != DEFAULT_GRAVITY:
        text += f"gravity_magnitude: {fmt_float(noise.gravity)}  # [ m / s^2 ]\n"
    Path(path).write_text(text)

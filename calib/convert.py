"""Calibration between the EuRoC layout (`mav0/camN/sensor.yaml`, `mav0/imu0/sensor.yaml`) and Kalibr's files
(`camchain-imucam.yaml`, `imu.yaml`), as `vio calib` converts it. Both readers and writers round-trip exactly."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mdvio.calib.euroc_yaml import (
    read_euroc_camera_yaml,
    read_euroc_imu_yaml,
    write_euroc_camera_yaml,
    write_euroc_imu_yaml,
)
from mdvio.calib.kalibr_yaml import read_kalibr_camchain, read_kalibr_imu, write_kalibr_camchain, write_kalibr_imu
from mdvio.calib.sensors import CameraSensor, ImuSensor
from mdvio.errors import InputError

FORMATS = ("euroc", "kalibr")
KALIBR_CAMCHAIN_NAMES = ("camchain-imucam.yaml", "camchain.yaml")
KALIBR_IMU_NAME = "imu.yaml"


@dataclass
class Calibration:
    """The cameras (cam0 first) and the IMU of one rig; `imu` is None where the files had none."""

    cameras: list[CameraSensor]
    imu: ImuSensor | None


def _euroc_mav0(path: Path) -> Path:
    return path if path.name == "mav0" else path / "mav0"


def read_euroc_calibration(path: Path) -> Calibration:
    """The `sensor.yaml` files of an EuRoC folder (the one holding `mav0/`, or `mav0` itself)."""
    mav0 = _euroc_mav0(path)
    if not (mav0 / "cam0" / "sensor.yaml").is_file():
        raise InputError(f"{mav0 / 'cam0' / 'sensor.yaml'}: missing (not an EuRoC folder?)")
    cameras = []
    for index in range(10):
        yaml_path = mav0 / f"cam{index}" / "sensor.yaml"
        if not yaml_path.is_file():
            break
        cameras.append(read_euroc_camera_yaml(yaml_path, name=f"cam{index}"))
    imu_path = mav0 / "imu0" / "sensor.yaml"
    return Calibration(cameras, read_euroc_imu_yaml(imu_path, name="imu0") if imu_path.is_file() else None)


def kalibr_camchain_path(path: Path) -> Path:
    """The camchain in a Kalibr folder (`camchain-imucam.yaml`, else `camchain.yaml`), or `path` if it is a file."""
    if path.is_file():
        return path
    for name in KALIBR_CAMCHAIN_NAMES:
        if (path / name).is_file():
            return path / name
    raise InputError(f"{path}: no {' or '.join(KALIBR_CAMCHAIN_NAMES)} (Kalibr's camera-IMU calibration)")


def read_kalibr_calibration(path: Path) -> Calibration:
    """A Kalibr camchain (the file, or a folder holding it) and the `imu.yaml` beside it, if any."""
    camchain = kalibr_camchain_path(path)
    imu_path = camchain.parent / KALIBR_IMU_NAME
    return Calibration(read_kalibr_camchain(camchain), read_kalibr_imu(imu_path) if imu_path.is_file() else None)


def read_calibration(fmt: str, path: Path) -> Calibration:
    """The calibration at `path` in format `fmt` (one of FORMATS)."""
    if not path.exists():
        raise InputError(f"{path}: no such file or folder")
    return read_euroc_calibration(path) if fmt == "euroc" else read_kalibr_calibration(path)


def calibration_files(fmt: str, out_dir: Path, calib: Calibration) -> list[Path]:
    """The files `write_calibration` writes for `calib` under `out_dir`."""
    if fmt == "kalibr":
        return [out_dir / KALIBR_CAMCHAIN_NAMES[0]] + ([out_dir / KALIBR_IMU_NAME] if calib.imu else [])
    mav0 = out_dir / "mav0"
    cams = [mav0 / f"cam{i}" / "sensor.yaml" for i in range(len(calib.cameras))]
    return cams + [mav0 / "imu0" / "sensor.yaml"]


def write_calibration(fmt: str, out_dir: Path, calib: Calibration) -> list[Path]:
    """Write `calib` under `out_dir` in format `fmt`; returns the files written."""
    files = calibration_files(fmt, out_dir, calib)
    for path in files:
        path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "kalibr":
        write_kalibr_camchain(files[0], calib.cameras)
        if calib.imu is not None:
            write_kalibr_imu(files[1], calib.imu)
        return files
    if calib.imu is None:
        raise InputError(f"{out_dir}: an EuRoC folder needs imu0/sensor.yaml, and the Kalibr files have no imu.yaml")
    for sensor, path in zip(calib.cameras, files, strict=False):
        write_euroc_camera_yaml(path, sensor)
    write_euroc_imu_yaml(files[-1], calib.imu)
    return files

"""Read an EuRoC/ASL sequence (`mav0/cam0`, optional `cam1`, `imu0`, optional `state_groundtruth_estimate0`).

What messy real data gets (each counted in `EurocSequence.warnings` under `"<sensor>.<kind>"` and logged once):
- IMU longer than the images: kept whole, the pipeline crops;
- a `data.csv` row whose image file is missing: skipped (`camN.missing_image`);
- an image that does not decode: kept, `Frame.load()` returns None (the pipeline counts it);
- malformed rows or NaN values: dropped (`.malformed_row`, `.nan_row`);
- then the streams' checks and repairs (order, duplicates, gaps, overlap, physical limits): `datasets.stream_checks`;
- no `state_groundtruth_estimate0/data.csv`: a TUM `groundtruth.txt` beside `mav0/` is used if present
  (`groundtruth.from_tum`), else `groundtruth` is None;
- no `cam0` or `imu0`, an unreadable `data.csv` or a malformed `sensor.yaml`: InputError naming file and field.
Frame timestamps are those of the files (camera clock); `cam0.timeshift_cam_imu_s` maps them to the IMU clock.
"""

from __future__ import annotations

import logging
from collections import Counter
from pathlib import Path

import cv2
import numpy as np

from mdvio.calib.euroc_yaml import read_euroc_camera_yaml, read_euroc_imu_yaml
from mdvio.calib.sensors import ImuSensor
from mdvio.datasets.euroc.csv_files import count, parse_numbers, read_rows
from mdvio.datasets.euroc.groundtruth import GroundTruth, read_groundtruth
from mdvio.datasets.sequence import RecordedSequence
from mdvio.datasets.stream_checks import check_streams
from mdvio.errors import InputError
from mdvio.types import Frame, ImuBatch

logger = logging.getLogger(__name__)

__all__ = ["EurocSequence", "GroundTruth", "load_gray", "open_euroc"]


def load_gray(path: str) -> np.ndarray | None:
    """The image at `path` as grayscale uint8 `(H, W)`, or None when it is missing or does not decode."""
    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if img is None or img.size == 0:
        return None
    return img


class EurocSequence(RecordedSequence):
    """An EuRoC/ASL folder's recording: `root` holds `mav0/`, whose CSV files and label images are named in
    messages."""

    @property
    def mav0(self) -> Path:
        """The `mav0/` folder."""
        return self.root / "mav0"

    @property
    def where(self) -> Path:
        """The `mav0/` folder (what messages about the sequence name)."""
        return self.mav0

    @property
    def labels_path(self) -> Path:
        """`mav0/cam0/labels`, where `vio synth` writes the motion labels (it may be missing)."""
        return self.mav0 / "cam0" / "labels"

    def stream_source(self, sensor: str) -> str:
        """The CSV file of `sensor` (`cam0`, `cam1`, `imu0`)."""
        return str(self.mav0 / sensor / "data.csv")


def _find_mav0(root: Path) -> Path:
    if (root / "mav0").is_dir():
        return root / "mav0"
    if root.name == "mav0" and root.is_dir():
        return root
    raise InputError(f"{root}: no mav0/ folder (expected an EuRoC/ASL sequence)")


def _require_dir(path: Path, what: str) -> Path:
    if not path.is_dir():
        raise InputError(f"{path}: missing ({what})")
    return path


def _read_frames(cam_dir: Path, cam_id: int, warnings: Counter) -> list[Frame]:
    """The frames listed in `camN/data.csv` whose image file exists, in file order (`check_streams` orders them)."""
    sensor = cam_dir.name
    t_ns, fields = read_rows(cam_dir / "data.csv", 1, sensor, warnings)
    paths = [cam_dir / "data" / row[0] for row in fields]
    exists = np.array([p.is_file() for p in paths], dtype=bool)
    count(warnings, f"{sensor}.missing_image", (~exists).sum())
    return [Frame(int(t_ns[i]), cam_id, str(paths[i]), loader=load_gray) for i in np.flatnonzero(exists)]


def _read_imu(imu_dir: Path, sensor: ImuSensor, warnings: Counter) -> ImuBatch:
    """`imu0/data.csv` (t, w_x, w_y, w_z, a_x, a_y, a_z) in the body frame.

    A non-identity `T_B_I` rotates the samples into the body; its lever arm is ignored (the body is the IMU in
    EuRoC and in everything mdvio writes). In file order: `check_streams` orders the samples.
    """
    name = imu_dir.name
    t_ns, fields = read_rows(imu_dir / "data.csv", 6, name, warnings)
    t_ns, values = parse_numbers(t_ns, fields, 6, name, warnings)
    R_B_I = sensor.T_B_I[:3, :3]
    return ImuBatch(t_ns, values[:, :3] @ R_B_I.T, values[:, 3:6] @ R_B_I.T)


def open_euroc(root: str | Path, cam1: bool = True) -> EurocSequence:
    """Read the sequence in `root` (the folder holding `mav0/`, or `mav0` itself). Repairs are counted in
    `warnings` and logged, one line per kind. `cam1=False` leaves a right camera out (a mono run: its files are
    neither read nor warned about)."""
    mav0 = _find_mav0(Path(root))
    warnings: Counter = Counter()
    cam0_dir = _require_dir(mav0 / "cam0", "every EuRoC sequence has cam0")
    imu_dir = _require_dir(mav0 / "imu0", "every EuRoC sequence has imu0")
    cam0 = read_euroc_camera_yaml(cam0_dir / "sensor.yaml", name="cam0")
    with_cam1 = cam1 and (mav0 / "cam1").is_dir()
    right = read_euroc_camera_yaml(mav0 / "cam1" / "sensor.yaml", name="cam1") if with_cam1 else None
    imu_sensor = read_euroc_imu_yaml(imu_dir / "sensor.yaml", name="imu0")
    frame_lists = {0: _read_frames(cam0_dir, 0, warnings)}
    if right is not None:
        frame_lists[1] = _read_frames(mav0 / "cam1", 1, warnings)
    sequence = EurocSequence(
        root=mav0.parent,
        cam0=cam0,
        cam1=right,
        imu_sensor=imu_sensor,
        imu=_read_imu(imu_dir, imu_sensor, warnings),
        groundtruth=read_groundtruth(mav0, warnings),
        warnings=warnings,
        frame_lists=frame_lists,
    )
    check_streams(sequence)
    for kind, n in sorted(warnings.items()):
        logger.warning("%s: %s x %d", mav0, kind, n)
    return sequence

"""Open what `vio run --sequence` names: an EuRoC/ASL folder or a ROS bag, with Kalibr calibration where given.

A folder keeps its `sensor.yaml` files unless `--calib` / `--imu-calib` replace them (then the IMU samples are
rotated into the body by the new `T_B_I`); a bag carries no calibration: it takes `--calib` / `--imu-calib`, or
else the Kalibr files beside it, named as Kalibr names them (`camchain-imucam-<bag name>.yaml`,
`imu-<bag name>.yaml`) or plainly (`camchain-imucam.yaml`, `imu.yaml`).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from mdvio.calib.kalibr_yaml import read_kalibr_camchain, read_kalibr_imu
from mdvio.datasets.euroc.reader import EurocSequence, open_euroc
from mdvio.datasets.rosbag.recording import BagTopics, is_bag, open_bag
from mdvio.datasets.sequence import RecordedSequence
from mdvio.datasets.stream_checks import check_streams
from mdvio.errors import InputError
from mdvio.types import ImuBatch

__all__ = ["BagTopics", "is_bag", "open_sequence"]


def _with_kalibr(seq: EurocSequence, want: BagTopics) -> EurocSequence:
    """The folder's sequence with the Kalibr cameras and IMU of `want` in place of its `sensor.yaml` files."""
    if want.calib is not None:
        cameras = read_kalibr_camchain(want.calib)
        seq.cam0 = cameras[0]
        seq.cam1 = cameras[1] if len(cameras) > 1 and seq.cam1 is not None else None
        if seq.cam1 is None:
            seq.frame_lists.pop(1, None)
        seq.inputs["calib"] = str(want.calib)
    if want.imu_calib is not None:
        sensor = read_kalibr_imu(want.imu_calib)
        R = sensor.T_B_I[:3, :3] @ seq.imu_sensor.T_B_I[:3, :3].T  # old body -> IMU -> new body
        seq.imu = ImuBatch(seq.imu.t_ns, seq.imu.gyro @ R.T, seq.imu.accel @ R.T)
        seq.imu_sensor = sensor
        seq.inputs["imu_calib"] = str(want.imu_calib)
    check_streams(seq)  # again: the time offset and the IMU's rotation may have changed
    return seq


def kalibr_beside(bag: Path, kind: str) -> Path | None:
    """The Kalibr file of `kind` (`camchain-imucam`, `imu`) that belongs to `bag`: in the bag's folder (or inside a
    ROS 2 bag folder), under Kalibr's own name for it first, then the plain one; None when there is none."""
    stem = bag.name.removesuffix(bag.suffix) if bag.is_file() else bag.name
    folders = [bag, bag.parent] if bag.is_dir() else [bag.parent]
    for name in (f"{kind}-{stem}.yaml", f"{kind}.yaml"):
        for folder in folders:
            if (folder / name).is_file():
                return folder / name
    return None


def open_sequence(path: str | Path, want: BagTopics | None = None) -> RecordedSequence:
    """The sequence at `path` (folder or bag) with the calibration and topics of `want` (for a bag without
    `want.calib` / `want.imu_calib`: the Kalibr files beside it, if any)."""
    path, want = Path(path), want or BagTopics()
    if is_bag(path):
        calib = want.calib or kalibr_beside(path, "camchain-imucam")
        imu_calib = want.imu_calib or kalibr_beside(path, "imu")
        return open_bag(path, replace(want, calib=calib, imu_calib=imu_calib))
    topic_flags = [want.image, want.image_right, want.imu, want.groundtruth]
    if any(flag is not None for flag in topic_flags):
        raise InputError(f"{path}: --image-topic, --imu-topic and --gt-topic are for bags, and this is a folder")
    seq = open_euroc(path, cam1=want.stereo)
    if want.calib is None and want.imu_calib is None:
        return seq
    return _with_kalibr(seq, want)

"""Read a ROS 1 bag, a ROS 2 bag (sqlite3 or MCAP) or a bare `.mcap` as a `BagSequence`, which offers what an EuRoC
folder's sequence does (`datasets.sequence`).

A bag carries no calibration: it comes from Kalibr files (`camchain-imucam.yaml`, `imu.yaml`). Topics are the
ones asked for, else the ones the calibration's `rostopic` names, else the only topic of the right type (two image
topics in name order for stereo). IMU samples and ground truth are read whole (they are small); images are only
indexed (their `header.stamp`) and decoded later, on request, by `datasets.rosbag.images`. Times are `header.stamp`.
Repairs are counted in `warnings` as for folders (duplicate or backwards stamps, `imu.default_noise` when no IMU
calibration was given).
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE
from mdvio.calib.kalibr_yaml import (
    read_kalibr_camchain,
    read_kalibr_camchain_topics,
    read_kalibr_imu,
    read_kalibr_imu_topic,
)
from mdvio.calib.sensors import CameraSensor, ImuSensor
from mdvio.datasets.euroc.csv_files import count, order_rows
from mdvio.datasets.rosbag.images import IMAGE_TYPES, BagImageStream, header_stamp_ns, image_to_gray
from mdvio.datasets.rosbag.poses import read_bag_groundtruth
from mdvio.datasets.rosbag.reader import open_reader, topic_listing
from mdvio.datasets.sequence import RecordedSequence
from mdvio.datasets.stream_checks import check_streams
from mdvio.errors import InputError
from mdvio.types import Frame, ImuBatch

logger = logging.getLogger(__name__)

IMU_TYPE = "sensor_msgs/msg/Imu"
BAG_SUFFIXES = (".bag", ".mcap", ".db3")
_TOPIC_OF = {"cam0": "image_topic", "cam1": "image_topic_right", "imu0": "imu_topic"}


class BagSequence(RecordedSequence):
    """A bag's recording: `root` is the bag; its streams are topics, and it has no label images."""

    def stream_source(self, sensor: str) -> str:
        """The bag and the topic of `sensor` (`cam0`, `cam1`, `imu0`)."""
        return f"{self.root}: topic {self.inputs.get(_TOPIC_OF[sensor], sensor)}"


@dataclass
class BagTopics:
    """What to read from a bag: the topics (None: found as the module says) and the calibration files."""

    calib: Path | None = None
    imu_calib: Path | None = None
    image: str | None = None
    image_right: str | None = None
    imu: str | None = None
    groundtruth: str | None = None
    stereo: bool = False


def is_bag(path: str | Path) -> bool:
    """Whether `path` is a ROS bag: a `.bag`, `.mcap` or `.db3` file, or a ROS 2 folder (`metadata.yaml`)."""
    path = Path(path)
    if path.is_dir():
        return (path / "metadata.yaml").is_file() and not (path / "mav0").is_dir()
    return path.is_file() and path.suffix in BAG_SUFFIXES


def _choose(
    path: Path, topics: dict[str, Any], types: tuple[str, ...], asked: str | None, named: str | None, what: str
) -> str:
    """The topic to read for `what`: `asked` (a flag; must exist), else `named` (the calibration's, if in the bag),
    else the only topic of one of `types`."""
    flag = {"camera": "--image-topic", "right camera": "--image-topic-right", "IMU": "--imu-topic"}.get(what, "")
    if asked is not None:
        if asked not in topics:
            raise InputError(f"{path}: {flag} {asked}: no such topic; the bag has: {topic_listing(topics)}")
        if topics[asked].msgtype not in types:
            raise InputError(f"{path}: {flag} {asked} is a {topics[asked].msgtype}, not a {' or '.join(types)}")
        return asked
    if named is not None and named in topics and topics[named].msgtype in types:
        return named
    found = sorted(name for name, info in topics.items() if info.msgtype in types)
    if len(found) == 1:
        return found[0]
    which = "none" if not found else f"{len(found)}"
    raise InputError(
        f"{path}: no single {what} topic ({' or '.join(types)}: {which}); choose one with {flag}; "
        f"the bag has: {topic_listing(topics)}"
    )


def _image_topics(path: Path, topics: dict[str, Any], want: BagTopics, named: list[str | None]) -> list[str]:
    """`[left]` or, for stereo, `[left, right]`."""
    named = [*named, None, None]
    if not want.stereo:
        return [_choose(path, topics, IMAGE_TYPES, want.image, named[0], "camera")]
    images = sorted(name for name, info in topics.items() if info.msgtype in IMAGE_TYPES)
    left, right = want.image or named[0], want.image_right or named[1]
    if left is None and right is None and len(images) == 2:
        left, right = images
    for topic, flag in ((left, "--image-topic"), (right, "--image-topic-right")):
        if topic is None or topic not in topics or topics[topic].msgtype not in IMAGE_TYPES:
            raise InputError(
                f"{path}: --stereo needs two image topics ({flag} {topic or '?'} is not one); "
                f"the bag has: {topic_listing(topics)}"
            )
    assert left is not None and right is not None
    return [left, right]


def _read_cameras(want: BagTopics, path: Path, n_cams: int) -> tuple[list[CameraSensor], list[str | None]]:
    if want.calib is None:
        raise InputError(
            f"{path}: a bag carries no calibration; give the Kalibr camchain with --calib, or put it beside the bag "
            f"as camchain-imucam.yaml (or camchain-imucam-<bag name>.yaml)"
        )
    cameras = read_kalibr_camchain(want.calib)
    if len(cameras) < n_cams:
        raise InputError(f"{want.calib}: --stereo needs two cameras (cam0, cam1), the camchain has {len(cameras)}")
    return cameras, read_kalibr_camchain_topics(want.calib)


def _read_imu_sensor(want: BagTopics, warnings: Counter) -> tuple[ImuSensor, str | None]:
    if want.imu_calib is None:
        count(warnings, "imu.default_noise", 1)  # the report shows the noise model was not the user's
        return ImuSensor(EUROC_IMU_NOISE), None
    return read_kalibr_imu(want.imu_calib), read_kalibr_imu_topic(want.imu_calib)


def _read_imu(reader: Any, topic: str, sensor: ImuSensor, warnings: Counter) -> ImuBatch:
    """Every sample of the IMU topic, by `header.stamp`, rotated into the body (as the folder reader does)."""
    connections = [c for c in reader.connections if c.topic == topic]
    t_ns, values = [], []
    for connection, _, raw in reader.messages(connections=connections):
        msg = reader.deserialize(raw, connection.msgtype)
        w, a = msg.angular_velocity, msg.linear_acceleration
        t_ns.append(int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec))
        values.append((w.x, w.y, w.z, a.x, a.y, a.z))
    stamps = np.asarray(t_ns, dtype=np.int64)
    samples = np.asarray(values, dtype=float).reshape(-1, 6)
    order = np.argsort(stamps, kind="stable")
    stamps, samples = stamps[order], samples[order]
    finite = np.all(np.isfinite(samples), axis=1)
    count(warnings, "imu0.nan_row", (~finite).sum())
    stamps, samples = stamps[finite], samples[finite]
    keep = order_rows(stamps, "imu0", warnings)
    R_B_I = sensor.T_B_I[:3, :3]
    return ImuBatch(stamps[keep], samples[keep, :3] @ R_B_I.T, samples[keep, 3:6] @ R_B_I.T)


def _index_images(reader: Any, path: Path, topics: list[str], ros2: bool) -> tuple[list[int], dict[str, list]]:
    """Bag times of every message of `topics` (the stream's order) and, per topic, `(stamp, ordinal)` pairs.

    Only the first message of each topic is decoded, to refuse an unreadable encoding before the run starts.
    """
    connections = [c for c in reader.connections if c.topic in topics]
    log_times: list[int] = []
    stamps: dict[str, list] = {topic: [] for topic in topics}
    for connection, log_t, raw in reader.messages(connections=connections):
        if not stamps[connection.topic]:
            try:
                image_to_gray(reader.deserialize(raw, connection.msgtype), connection.msgtype)
            except ValueError as err:
                raise InputError(f"{path}: topic {connection.topic}: {err}") from None
        stamps[connection.topic].append((header_stamp_ns(raw, ros2), len(log_times)))
        log_times.append(log_t)
    return log_times, stamps


def _frames(stream: BagImageStream, cam: int, pairs: list, warnings: Counter) -> list[Frame]:
    """The frames of one camera topic in stamp order (duplicates and stamps going back dropped and counted)."""
    sensor = f"cam{cam}"
    pairs = sorted(pairs, key=lambda p: p[1])  # bag order first, so "backwards" means as recorded
    t_ns = np.array([p[0] for p in pairs], dtype=np.int64)
    keep = order_rows(t_ns, sensor, warnings)
    frames = []
    for i in keep:
        stamp, ordinal = pairs[i]
        key = f"{stream.path}:{stream.topics[cam]}@{stamp}"
        stream.add(key, ordinal)
        frames.append(Frame(int(stamp), cam, key, loader=stream.load))
    return frames


def _camera_rate(frames: list[Frame], sensor: CameraSensor) -> CameraSensor:
    """The camera with the rate its stamps show (Kalibr files have none)."""
    if len(frames) > 1:
        sensor.rate_hz = float(1e9 / np.median(np.diff([f.t_ns for f in frames])))
    return sensor


def open_bag(path: str | Path, want: BagTopics) -> BagSequence:
    """Read the bag at `path` with the calibration and topics of `want`; images are decoded only on request."""
    path = Path(path)
    warnings: Counter = Counter()
    n_cams = 2 if want.stereo else 1
    cameras, cam_topics = _read_cameras(want, path, n_cams)
    imu_sensor, imu_named = _read_imu_sensor(want, warnings)
    reader = open_reader(path)
    try:
        topics = reader.topics
        image_topics = _image_topics(path, topics, want, cam_topics)
        imu_topic = _choose(path, topics, (IMU_TYPE,), want.imu, imu_named, "IMU")
        imu = _read_imu(reader, imu_topic, imu_sensor, warnings)
        log_times, stamps = _index_images(reader, path, image_topics, reader.is2)
        groundtruth, gt_topic = read_bag_groundtruth(reader, path, want.groundtruth, warnings)
    except BaseException:
        reader.close()
        raise
    # the open reader goes on to the image stream: opening a bag again reads its whole index once more
    stream = BagImageStream(path, image_topics, log_times, reader)
    frame_lists = {cam: _frames(stream, cam, stamps[topic], warnings) for cam, topic in enumerate(image_topics)}
    inputs = {"image_topic": image_topics[0], "imu_topic": imu_topic, "calib": str(want.calib)}
    if want.stereo:
        inputs["image_topic_right"] = image_topics[1]
    if want.imu_calib is not None:
        inputs["imu_calib"] = str(want.imu_calib)
    if gt_topic is not None:
        inputs["groundtruth_topic"] = gt_topic
    sequence = BagSequence(
        root=path,
        cam0=_camera_rate(frame_lists[0], cameras[0]),
        cam1=_camera_rate(frame_lists[1], cameras[1]) if want.stereo else None,
        imu_sensor=imu_sensor,
        imu=imu,
        groundtruth=groundtruth,
        warnings=warnings,
        frame_lists=frame_lists,
        inputs=inputs,
    )
    check_streams(sequence)  # also refuses an empty stream, naming its topic
    for kind, n in sorted(warnings.items()):
        logger.warning("%s: %s x %d", path, kind, n)
    return sequence

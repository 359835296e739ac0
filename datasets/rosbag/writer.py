"""Write an EuRoC/ASL sequence as a ROS bag with `rosbags`' writers: the bags the tests and benchmarks read.

ROS 1 (`.bag`) or ROS 2 (a folder, MCAP or sqlite3 storage); images as `sensor_msgs/Image` (mono8) or as
`sensor_msgs/CompressedImage` holding the PNG files' own bytes, so a reader gives back the folder's pixels exactly.
Topics as Kalibr and the EuRoC bags name them: `/camN/image_raw`, `/imu0`, ground truth `/groundtruth` (PoseStamped).
Messages are written in stamp order, with the stamp as bag time.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mdvio.datasets.euroc.reader import load_gray
from mdvio.datasets.sequence import Sequence
from mdvio.eval.trajectory_io import quat_wxyz


@dataclass
class BagLayout:
    """What `write_bag` writes: the format, the image message, which cameras, how many frames, which streams."""

    ros2: bool = False
    storage: str = "mcap"  # ROS 2 only: "mcap" or "sqlite3"
    compressed: bool = False
    cams: tuple[int, ...] = (0,)
    max_frames: int | None = None
    imu: bool = True
    groundtruth: bool = True


def _stamp(types: Any, t_ns: int, ros2: bool, frame_id: str) -> Any:
    Time, Header = types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"]
    stamp = Time(sec=int(t_ns) // 1_000_000_000, nanosec=int(t_ns) % 1_000_000_000)
    return Header(stamp=stamp, frame_id=frame_id) if ros2 else Header(seq=0, stamp=stamp, frame_id=frame_id)


def _image(types: Any, header: Any, path: str, compressed: bool) -> Any:
    if compressed:
        data = np.frombuffer(Path(path).read_bytes(), dtype=np.uint8)
        return types["sensor_msgs/msg/CompressedImage"](header=header, format="png", data=data)
    gray = load_gray(path)
    assert gray is not None, path
    h, w = gray.shape
    return types["sensor_msgs/msg/Image"](
        header=header, height=h, width=w, encoding="mono8", is_bigendian=0, step=w, data=gray.reshape(-1)
    )


def _imu(types: Any, header: Any, gyro: np.ndarray, accel: np.ndarray) -> Any:
    Vector3, Quaternion = types["geometry_msgs/msg/Vector3"], types["geometry_msgs/msg/Quaternion"]
    zeros = np.zeros(9)
    return types["sensor_msgs/msg/Imu"](
        header=header,
        orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.concatenate([[-1.0], zeros[1:]]),  # -1: no orientation estimate (REP 145)
        angular_velocity=Vector3(x=float(gyro[0]), y=float(gyro[1]), z=float(gyro[2])),
        angular_velocity_covariance=zeros,
        linear_acceleration=Vector3(x=float(accel[0]), y=float(accel[1]), z=float(accel[2])),
        linear_acceleration_covariance=zeros,
    )


def _pose(types: Any, header: Any, T: np.ndarray) -> Any:
    Point, Quaternion = types["geometry_msgs/msg/Point"], types["geometry_msgs/msg/Quaternion"]
    qw, qx, qy, qz = quat_wxyz(T[:3, :3][None])[0]
    pose = types["geometry_msgs/msg/Pose"](
        position=Point(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
        orientation=Quaternion(x=float(qx), y=float(qy), z=float(qz), w=float(qw)),
    )
    return types["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)


def _messages(seq: Sequence, layout: BagLayout) -> list[tuple[int, str, str, Any]]:
    """`(t_ns, topic, msgtype, build)` for every message, in stamp order; `build(types)` makes the message."""
    out: list[tuple[int, str, str, Any]] = []
    image_type = "sensor_msgs/msg/CompressedImage" if layout.compressed else "sensor_msgs/msg/Image"
    for cam in layout.cams:
        for frame in seq.frames(cam)[: layout.max_frames]:
            out.append((frame.t_ns, f"/cam{cam}/image_raw", image_type, ("image", frame.path, f"cam{cam}")))
    if layout.imu:
        for i, t_ns in enumerate(seq.imu.t_ns):
            out.append((int(t_ns), "/imu0", "sensor_msgs/msg/Imu", ("imu", i, "imu0")))
    if layout.groundtruth and seq.groundtruth is not None:
        for i, t_ns in enumerate(seq.groundtruth.t_ns):
            out.append((int(t_ns), "/groundtruth", "geometry_msgs/msg/PoseStamped", ("pose", i, "world")))
    out.sort(key=lambda m: (m[0], m[1]))
    return out


def write_bag(seq: Sequence, path: str | Path, layout: BagLayout | None = None) -> Path:
    """Write `seq` (IMU samples as the folder holds them: the body is the IMU) to a new bag at `path`."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    layout, path = layout or BagLayout(), Path(path)
    store = get_typestore(Stores.ROS2_HUMBLE if layout.ros2 else Stores.ROS1_NOETIC)
    types = store.types
    if layout.ros2:
        plugin = StoragePlugin.MCAP if layout.storage == "mcap" else StoragePlugin.SQLITE3
        writer: Any = Writer2(path, version=9, storage_plugin=plugin)
    else:
        writer = Writer1(path)
    serialize = store.serialize_cdr if layout.ros2 else store.serialize_ros1
    with writer:
        connections: dict[str, Any] = {}
        for t_ns, topic, msgtype, (kind, what, frame_id) in _messages(seq, layout):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            header = _stamp(types, t_ns, layout.ros2, frame_id)
            if kind == "image":
                msg = _image(types, header, what, layout.compressed)
            elif kind == "imu":
                msg = _imu(types, header, seq.imu.gyro[what], seq.imu.accel[what])
            else:
                assert seq.groundtruth is not None
                msg = _pose(types, header, seq.groundtruth.T_W_B[what])
            writer.write(connections[topic], t_ns, serialize(msg, msgtype))
    return path

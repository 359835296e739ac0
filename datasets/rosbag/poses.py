"""Ground-truth poses from a bag topic: `geometry_msgs/PoseStamped`, `PoseWithCovarianceStamped`,
`TransformStamped` or `nav_msgs/Odometry`, by `header.stamp`, taken as `T_W_B` as they are (as evo does).

For `vio run` the topic is the one asked for, else the only pose topic in the bag (none or several: no ground
truth, and a warning for several); `vio eval --gt BAG --gt-topic T` reads one through `read_bag_poses`.
"""

from __future__ import annotations

import logging
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from mdvio.datasets.euroc.csv_files import count, drop_nonfinite, order_rows
from mdvio.datasets.euroc.groundtruth import GroundTruth
from mdvio.datasets.rosbag.reader import open_reader, topic_listing
from mdvio.errors import InputError
from mdvio.eval.trajectory_io import rotations_from_quat

logger = logging.getLogger(__name__)

POSE_TYPES = (
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs/msg/TransformStamped",
    "nav_msgs/msg/Odometry",
)
GT_SENSOR = "groundtruth"


def _position_quat(msg: Any, msgtype: str) -> tuple[float, ...]:
    """`(x, y, z, qx, qy, qz, qw)` of one pose message."""
    if msgtype.endswith("TransformStamped"):
        p, q = msg.transform.translation, msg.transform.rotation
    elif msgtype.endswith("PoseStamped"):
        p, q = msg.pose.position, msg.pose.orientation
    else:  # Odometry, PoseWithCovarianceStamped: a pose with covariance
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return (p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def _read_topic(reader: Any, path: Path, topic: str, warnings: Counter) -> tuple[np.ndarray, np.ndarray]:
    """`(t_ns (N,), T_W_B (N, 4, 4))` of the pose topic, in stamp order, bad rows dropped and counted."""
    topics = reader.topics
    if topic not in topics or topics[topic].msgtype not in POSE_TYPES:
        what = "no such topic" if topic not in topics else f"a {topics[topic].msgtype}, not a pose"
        raise InputError(f"{path}: ground-truth topic {topic}: {what}; the bag has: {topic_listing(topics)}")
    t_ns, rows = [], []
    for connection, _, raw in reader.messages(connections=[c for c in reader.connections if c.topic == topic]):
        msg = reader.deserialize(raw, connection.msgtype)
        t_ns.append(int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec))
        rows.append(_position_quat(msg, connection.msgtype))
    stamps, values = drop_nonfinite(np.asarray(t_ns, dtype=np.int64), np.reshape(rows, (-1, 7)), GT_SENSOR, warnings)
    order = np.argsort(stamps, kind="stable")
    stamps, values = stamps[order], values[order]
    keep = order_rows(stamps, GT_SENSOR, warnings)
    stamps, values = stamps[keep], values[keep]
    if len(stamps) < 2:
        raise InputError(f"{path}: ground-truth topic {topic}: fewer than 2 usable poses")
    T_W_B = np.tile(np.eye(4), (len(stamps), 1, 1))
    T_W_B[:, :3, :3] = rotations_from_quat(values[:, 3:7], "xyzw")
    T_W_B[:, :3, 3] = values[:, :3]
    return stamps, T_W_B


def read_bag_poses(path: str | Path, topic: str | None) -> tuple[np.ndarray, np.ndarray]:
    """`(t_ns (N,), T_W_B (N, 4, 4))` of the pose topic `topic` of the bag at `path` (None: its only pose topic)."""
    path = Path(path)
    reader = open_reader(path)
    try:
        if topic is None:
            found = sorted(name for name, info in reader.topics.items() if info.msgtype in POSE_TYPES)
            if len(found) != 1:
                raise InputError(
                    f"{path}: {len(found) or 'no'} pose topics; choose one with --gt-topic; "
                    f"the bag has: {topic_listing(reader.topics)}"
                )
            topic = found[0]
        return _read_topic(reader, path, topic, Counter())
    finally:
        reader.close()


def read_bag_groundtruth(
    reader: Any, path: Path, topic: str | None, warnings: Counter
) -> tuple[GroundTruth | None, str | None]:
    """The ground truth of an opened bag and its topic: `topic`, else the bag's only pose topic, else none.

    Velocity is the finite difference of the positions, the biases are NaN (source `"bag"`).
    """
    if topic is None:
        found = sorted(name for name, info in reader.topics.items() if info.msgtype in POSE_TYPES)
        if len(found) > 1:
            count(warnings, f"{GT_SENSOR}.several_pose_topics", 1)
            logger.warning("%s: pose topics %s: no ground truth (choose one with --gt-topic)", path, ", ".join(found))
        if len(found) != 1:
            return None, None
        topic = found[0]
    t_ns, T_W_B = _read_topic(reader, path, topic, warnings)
    t_s = (t_ns - t_ns[0]) * 1e-9
    v_W = np.gradient(T_W_B[:, :3, 3], t_s, axis=0)
    nan3 = np.full((len(t_ns), 3), np.nan)
    return GroundTruth(t_ns, T_W_B, v_W, nan3, nan3.copy(), source="bag"), topic

"""Camera images out of a ROS bag, decoded one at a time as the pipeline asks for them, in time order.

The bag is read once, front to back, by a message iterator that the loader advances to the frame asked for; a
10 GB bag is never held in memory. A message passed over (the other camera of a stereo pair) waits in a small
buffer; a frame asked for out of order restarts the iterator at that frame's bag time, so every order is served.
Messages: `sensor_msgs/Image` (mono8, mono16 scaled to 8 bits, rgb8/bgr8/rgba8/bgra8 to gray) and
`sensor_msgs/CompressedImage` (anything OpenCV decodes).
"""

from __future__ import annotations

import bisect
import threading
from collections import OrderedDict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from mdvio.datasets.rosbag.reader import open_reader
from mdvio.errors import InputError

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
_HELD_MAX = 16  # passed-over messages kept for a later request (stereo partners); more restart the iterator
_TO_GRAY = {
    "rgb8": cv2.COLOR_RGB2GRAY,
    "bgr8": cv2.COLOR_BGR2GRAY,
    "rgba8": cv2.COLOR_RGBA2GRAY,
    "bgra8": cv2.COLOR_BGRA2GRAY,
}
SUPPORTED_ENCODINGS = ("mono8", "8UC1", "mono16", "16UC1", *_TO_GRAY)


def header_stamp_ns(raw: bytes | memoryview, ros2: bool) -> int:
    """`header.stamp` in ns of a serialized message that starts with a `std_msgs/Header`, without deserializing it.

    ROS 1 puts `seq` (uint32) first, ROS 2's CDR a 4-byte encapsulation header: `sec`, `nsec` follow at byte 4 in
    both (little-endian in ROS 1, CDR's byte order in ROS 2).
    """
    order = ">" if ros2 and raw[1] == 0 else "<"
    sec, nsec = np.frombuffer(raw, dtype=f"{order}u4", count=2, offset=4)
    return int(sec) * 1_000_000_000 + int(nsec)


def image_to_gray(msg: Any, msgtype: str) -> np.ndarray | None:
    """The message's image as grayscale uint8 `(H, W)`; None when it does not decode. An encoding mdvio does not
    read is a ValueError (the reader checks it once per topic, up front)."""
    if msgtype.endswith("CompressedImage"):
        img = cv2.imdecode(np.frombuffer(msg.data, dtype=np.uint8), cv2.IMREAD_GRAYSCALE)
        return img if img is not None and img.size else None
    height, width, step, encoding = int(msg.height), int(msg.width), int(msg.step), str(msg.encoding)
    data = np.asarray(msg.data, dtype=np.uint8)
    if height * step > data.size or height == 0 or width == 0:
        return None
    rows = data[: height * step].reshape(height, step)
    if encoding in ("mono8", "8UC1"):
        return np.ascontiguousarray(rows[:, :width])
    if encoding in ("mono16", "16UC1"):
        dtype = ">u2" if msg.is_bigendian else "<u2"
        return (rows[:, : 2 * width].copy().view(dtype) >> 8).astype(np.uint8)
    if encoding in _TO_GRAY:
        channels = 4 if encoding.endswith("a8") else 3
        color = np.ascontiguousarray(rows[:, : channels * width]).reshape(height, width, channels)
        return cv2.cvtColor(color, _TO_GRAY[encoding])
    raise ValueError(f"image encoding {encoding!r} (mdvio reads {', '.join(SUPPORTED_ENCODINGS)})")


class BagImageStream:
    """Decodes the image messages of some topics of one bag on request, reading the bag front to back.

    `add(key, ordinal)` registers a frame: `ordinal` is the message's position among `log_times_ns`, the bag
    times of every message of those topics in the bag's order. `load(key)` is a `Frame` loader.
    """

    def __init__(self, path: Path, topics: list[str], log_times_ns: list[int], reader: Any = None) -> None:
        self.path, self.topics = path, topics
        self._log_times = log_times_ns
        self._ordinal: dict[str, int] = {}
        self._held: OrderedDict[int, tuple[Any, bytes]] = OrderedDict()
        self._wanted: set[int] = set()
        self._reader: Any = reader  # an open reader of `path` to start from (None: opened on the first load)
        self._messages: Iterator[tuple[Any, int, bytes]] | None = None
        self._next = 0  # ordinal of the message the iterator yields next
        self._lock = threading.Lock()  # the prefetch thread decodes; nothing else should race it
        self.restarts = 0

    def add(self, key: str, ordinal: int) -> None:
        """Register the frame `key` as the message at `ordinal`."""
        self._ordinal[key] = ordinal
        self._wanted.add(ordinal)

    def load(self, key: str) -> np.ndarray | None:
        """The gray image of frame `key`, or None when its message does not decode."""
        with self._lock:
            connection, raw = self._fetch(self._ordinal[key])
            msg = self._reader.deserialize(raw, connection.msgtype)
        try:
            return image_to_gray(msg, connection.msgtype)
        except ValueError as err:
            raise InputError(f"{self.path}: topic {connection.topic}: {err}") from None

    def close(self) -> None:
        """Close the bag (a later `load` opens it again)."""
        if self._reader is not None:
            self._reader.close()
        self._reader, self._messages = None, None
        self._held.clear()

    def _fetch(self, ordinal: int) -> tuple[Any, bytes]:
        if ordinal in self._held:
            return self._held.pop(ordinal)
        if self._messages is None or ordinal < self._next:
            self._restart(ordinal)
        assert self._messages is not None
        for connection, _, raw in self._messages:
            here = self._next
            self._next += 1
            if here == ordinal:
                return connection, raw
            if here in self._wanted:
                self._held[here] = (connection, raw)
                if len(self._held) > _HELD_MAX:
                    self._held.popitem(last=False)
        raise InputError(f"{self.path}: the bag ended before image message {ordinal} (was it changed while read?)")

    def _restart(self, ordinal: int) -> None:
        """Iterate again from the first message at `ordinal`'s bag time (the start of the bag, usually)."""
        if self._reader is None:
            self._reader = open_reader(self.path)
        elif self._messages is not None:
            self.restarts += 1
        connections = [c for c in self._reader.connections if c.topic in self.topics]
        start = self._log_times[ordinal]
        self._next = bisect.bisect_left(self._log_times, start)
        self._messages = self._reader.messages(connections=connections, start=start)
        self._held.clear()

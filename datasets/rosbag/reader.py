"""Opening a ROS bag with `rosbags` (no ROS install) and naming its topics in error messages."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mdvio.errors import InputError


def open_reader(path: Path) -> Any:
    """An opened `rosbags` AnyReader on the bag at `path` (a ROS 1 `.bag`, a ROS 2 folder, `.mcap` or `.db3`).

    ROS 2 bags without message definitions are read with the Humble type store; an unreadable bag is an InputError.
    """
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as err:
        raise InputError(f"{path}: cannot read the bag ({err})") from None
    return reader


def topic_listing(topics: dict[str, Any]) -> str:
    """`/a (sensor_msgs/msg/Image), /b (...)`: the bag's topics for an error message."""
    return ", ".join(f"{name} ({info.msgtype})" for name, info in sorted(topics.items())) or "no topics at all"

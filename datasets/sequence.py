"""The one interface every recording offers the pipeline, whatever it was read from.

`Sequence` is what the pipeline, the report and the tools use; `RecordedSequence` holds what every recording read
from a file has. A provider per format builds a `RecordedSequence` subclass: `datasets.euroc.reader.EurocSequence`
(an EuRoC/ASL folder), `datasets.rosbag.recording.BagSequence` (a ROS 1 or ROS 2 bag). What differs between formats,
where a stream came from (for messages) and whether there are label images, is the provider's to say, so no code
outside the providers asks which format a sequence is. `datasets.open_sequence.open_sequence` picks the provider.

Every provider ends with `datasets.stream_checks.check_streams`, so `streams` is set on every sequence it returns.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from mdvio.calib.sensors import CameraSensor, ImuSensor
from mdvio.errors import InputError
from mdvio.types import Frame, ImuBatch

if TYPE_CHECKING:
    from mdvio.datasets.euroc.groundtruth import GroundTruth
    from mdvio.datasets.stream_checks import StreamSummary


class Sequence(Protocol):
    """A recording's cameras, IMU, ground truth and frames, with its streams checked."""

    cam0: CameraSensor
    cam1: CameraSensor | None
    imu_sensor: ImuSensor
    imu: ImuBatch
    groundtruth: GroundTruth | None
    warnings: Counter
    streams: StreamSummary | None
    inputs: dict[str, str]

    @property
    def where(self) -> Path:
        """What messages about the sequence name."""
        ...

    @property
    def labels_path(self) -> Path | None:
        """Where the format keeps cam0's motion-label images, or None."""
        ...

    @property
    def labels_dir(self) -> Path | None:
        """cam0's motion-label images, or None."""
        ...

    def stream_source(self, sensor: str) -> str:
        """Where `sensor`'s stream comes from, for messages."""
        ...

    def camera(self, cam: int = 0) -> CameraSensor:
        """The calibration of camera `cam`."""
        ...

    def frames(self, cam: int = 0) -> list[Frame]:
        """The frames of camera `cam` in time order."""
        ...


@dataclass
class RecordedSequence:
    """A recording as read: calibration, all IMU samples, frame lists per camera, ground truth, checked streams.

    `inputs` says where each stream came from (topics, calibration files), for the report; `warnings` counts the
    repairs made while reading, under `"<sensor>.<kind>"`.
    """

    root: Path  # what the user named: the folder holding mav0/, or the bag
    cam0: CameraSensor
    cam1: CameraSensor | None
    imu_sensor: ImuSensor
    imu: ImuBatch
    groundtruth: GroundTruth | None
    warnings: Counter = field(default_factory=Counter)
    frame_lists: dict[int, list[Frame]] = field(default_factory=dict, repr=False)
    streams: StreamSummary | None = None  # set by `check_streams`, which every provider ends with
    inputs: dict[str, str] = field(default_factory=dict)

    @property
    def where(self) -> Path:
        """What messages about the sequence name (the `mav0/` folder, the bag)."""
        return self.root

    @property
    def labels_path(self) -> Path | None:
        """Where the format keeps cam0's motion-label images (as `vio synth` writes them; the folder may be
        missing), None where it has none."""
        return None

    @property
    def labels_dir(self) -> Path | None:
        """cam0's motion-label images, None where there are none."""
        path = self.labels_path
        return path if path is not None and path.is_dir() else None

    def stream_source(self, sensor: str) -> str:
        """Where `sensor`'s stream (`cam0`, `cam1`, `imu0`) comes from, for messages."""
        return f"{self.where}: {sensor}"

    def camera(self, cam: int = 0) -> CameraSensor:
        """The calibration of camera `cam` (0 or 1); InputError when the sequence has no such camera."""
        sensor = self.cam0 if cam == 0 else self.cam1 if cam == 1 else None
        if sensor is None:
            raise InputError(f"{self.where}: no cam{cam} in this sequence")
        return sensor

    def frames(self, cam: int = 0) -> list[Frame]:
        """The frames of camera `cam` in time order; images are decoded by `Frame.load()`."""
        self.camera(cam)
        return list(self.frame_lists[cam])

"""A run's view off the critical path: the pipeline `put`s records (`vio.viewer.events`) and returns at once; one
thread of this module's own adds the tracks' tails, encodes the image once (JPEG) and hands every record to the
writers (Rerun, MCAP) in order.

A file must hold every frame, so with a file writer a frame waits for room in the queue; a live viewer alone
drops frames from the view when it falls behind, never from the estimator (`dropped_frames` counts them)."""

from __future__ import annotations

import logging
import queue
import threading
from collections import deque
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from mdvio.errors import InputError
from mdvio.vio.viewer.events import CameraSetup, FrameView, ViewItem

log = logging.getLogger(__name__)

TAIL_FRAMES = 10  # a track's polyline: its last this many positions
JPEG_QUALITY = 85
_QUEUE_FRAMES = 32  # frames waiting for the writers (~0.4 MB each at 752x480)
_STOP = object()


class ViewWriter(Protocol):
    """A sink for view records: `write` gets them in the order they happened, `close` once at the end."""

    def write(self, item: ViewItem | CameraSetup) -> None:
        """Take one record."""
        ...

    def close(self) -> None:
        """Finish the output (a file is complete after this)."""
        ...


class TrackTails:
    """Each live track's last `TAIL_FRAMES` pixel positions."""

    def __init__(self, length: int = TAIL_FRAMES) -> None:
        self.length = length
        self.tails: dict[int, deque[tuple[float, float]]] = {}

    def update(self, ids: np.ndarray, uv: np.ndarray) -> list[np.ndarray]:
        """Add one frame's live tracks; returns their polylines `(n, 2)`, in `ids` order (tracks gone are forgotten)."""
        tails = {}
        for tid, (u, v) in zip(ids.tolist(), uv.tolist(), strict=True):
            tail = self.tails.get(tid) or deque(maxlen=self.length)
            tail.append((u, v))
            tails[tid] = tail
        self.tails = tails
        return [np.array(tail, np.float32) for tail in tails.values()]


def encode_jpeg(image: np.ndarray, quality: int = JPEG_QUALITY) -> bytes:
    """`(H, W)` uint8 -> JPEG bytes."""
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("the image does not encode as JPEG")
    return data.tobytes()


class RunView:
    """Records to `writers` on a thread; `drop_when_behind`: a full queue drops frames instead of waiting."""

    def __init__(self, writers: list[ViewWriter], drop_when_behind: bool = False) -> None:
        self.writers = writers
        self.drop_when_behind = drop_when_behind
        self.dropped_frames = 0
        self.error: str | None = None
        self._frames_queued = 0
        self._queue: queue.Queue = queue.Queue()
        self._room = threading.Semaphore(_QUEUE_FRAMES)
        self._tails = TrackTails()
        self._thread = threading.Thread(target=self._serve, name="mdvio-view", daemon=True)
        self._thread.start()

    def put(self, item: ViewItem | CameraSetup) -> None:
        """Queue one record (a frame may wait for room, or be dropped from the view: see the class)."""
        if isinstance(item, FrameView) and not self._room.acquire(blocking=not self.drop_when_behind):
            self.dropped_frames += 1
            return
        self._queue.put(item)

    def close(self) -> None:
        """Write what is queued, then close the writers (the files are complete after this)."""
        self._queue.put(_STOP)
        self._thread.join()
        for writer in self.writers:
            try:
                writer.close()
            except Exception as exc:  # noqa: BLE001 (a viewer never fails the run it shows)
                self._fail(exc)

    def _serve(self) -> None:
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            if isinstance(item, FrameView):
                self._room.release()
                item.tails = self._tails.update(item.track_ids, item.track_uv)
                item.jpeg = encode_jpeg(item.image)
            if self.error is not None:
                continue  # one failure stops the writing; the run goes on
            try:
                for writer in self.writers:
                    writer.write(item)
            except Exception as exc:  # noqa: BLE001 (a viewer never fails the run it shows)
                self._fail(exc)

    def _fail(self, exc: Exception) -> None:
        if self.error is None:
            self.error = f"{type(exc).__name__}: {exc}"
            log.warning("the viewer output stopped: %s (the run goes on)", self.error)


def open_view(
    rrd: Path | None = None,
    mcap: Path | None = None,
    viewer: str | None = None,
    name: str = "mdvio run",
    overwrite: bool = False,
) -> RunView | None:
    """The view `vio run --view / --rrd / --mcap` asks for, or None when none is asked.

    `viewer`: "spawn" or a live viewer's address. An existing output file is refused unless `overwrite`; a missing
    extra is a one-line `InputError` naming it, before anything runs."""
    for flag, path in (("--rrd", rrd), ("--mcap", mcap)):
        if path is None:
            continue
        if path.exists() and not overwrite:
            raise InputError(f"{flag} {path}: the file exists (--overwrite replaces it)")
        if not path.parent.is_dir():
            raise InputError(f"{flag} {path}: no such folder {path.parent}")
    writers: list[ViewWriter] = []
    if rrd is not None or viewer is not None:
        from mdvio.vio.viewer.rerun_writer import RerunWriter

        writers.append(RerunWriter(rrd, viewer, name))
    if mcap is not None:
        from mdvio.vio.viewer.mcap_writer import McapWriter

        writers.append(McapWriter(mcap))
    if not writers:
        return None
    return RunView(writers, drop_when_behind=rrd is None and mcap is None)

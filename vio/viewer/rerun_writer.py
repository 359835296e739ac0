"""View records (`vio.viewer.events`) as a Rerun recording, to a live viewer and/or an `.rrd` file.

The viewer is spawned or found at an address. The entities, on the timelines `frame` (camera frame index) and
`time` (since the first frame):

- `world/body` (pose, causal), `world/body/camera` (extrinsics + pinhole: the frustum), and under it `image`,
  `classes` (the classifier's class map), `corners/kept`, `corners/dropped` (class-coloured), `tracks` (tails);
- `world/trajectory/causal`, `world/trajectory/smoothed`, `world/groundtruth` (se3-aligned), `world/points` (the
  window's), `world/gravity`; `world/trajectories/NAME` for whole trajectories (`vio view`);
- `plots/...`: tracks a frame, filter drops per class, stage and backend milliseconds, biases, the IMU;
- `events`: resets, splits and failures as text.

`rerun-sdk` is the `viz` extra: without it, `RerunWriter` is a one-line `InputError`."""

from __future__ import annotations

import socket
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from mdvio.classes import CLASS_NAMES, VOID
from mdvio.errors import InputError
from mdvio.types import StateEstimate
from mdvio.vio.viewer.events import (
    CLASS_RGB,
    UNKNOWN_CLASS,
    BackendView,
    CameraSetup,
    EventView,
    FrameView,
    GroundTruthView,
    TrajectoryView,
    ViewItem,
)

EXTRA_HINT = "pip install 'mdvio[viz]'"
RERUN_UNKNOWN = 3  # the class id of a tied or unknown corner (-1 in the records): Rerun's class ids are unsigned
CLASS_COLORS = {RERUN_UNKNOWN if cls == UNKNOWN_CLASS else cls: rgb for cls, rgb in CLASS_RGB.items()}
_DROPPED_ALPHA = 110
_TAIL_RGB = (250, 220, 60)  # tracks without a class (no classifier); else each in its class's colour
_STRIP_EVERY = 5  # the trajectory's line is re-sent every this many poses (each send holds the whole line)
# the time series go out as columns every this many frames: one `log` a value costs more than the whole frame's
# image (bench/bench_view_cost.py measures what recording costs a run)
_SERIES_EVERY = 20
_FLUSH_TIMEOUT_S = 10.0  # a live viewer that went away must not keep a finished (or interrupted) run from ending
CAMERA = "world/body/camera"


def _rerun() -> Any:
    try:
        import rerun
    except ImportError:
        raise InputError(f"the viewer needs rerun-sdk: {EXTRA_HINT}") from None
    return rerun


def _check_listening(address: str) -> None:
    """A one-line `InputError` when nothing listens at the viewer's address (Rerun would only log errors, late)."""
    url = urlsplit(address)
    if not url.scheme.startswith("rerun") or url.hostname is None:
        raise InputError(f"--view {address}: expected a Rerun address like rerun+http://HOST:9876/proxy")
    try:
        socket.create_connection((url.hostname, url.port or 9876), timeout=3.0).close()
    except OSError as err:
        why = err.strerror or err
        raise InputError(f"--view {address}: no viewer answers there ({why}); start one with `rerun`") from None


def class_ids(classes: np.ndarray) -> np.ndarray:
    """Record class ids (-1 unknown) -> the recording's (unknown = `RERUN_UNKNOWN`)."""
    return np.where(np.asarray(classes) < 0, RERUN_UNKNOWN, classes).astype(np.uint16)


class RerunWriter:
    """Writes view records to a Rerun recording.

    Args:
        rrd: the file to record to, or None.
        viewer: None (no live viewer), "spawn" (start one), or a viewer's gRPC address
            (`rerun+http://HOST:9876/proxy`).
        name: the recording's name in the viewer (e.g. the sequence's).
    """

    def __init__(self, rrd: Path | None = None, viewer: str | None = None, name: str = "mdvio run") -> None:
        rr = _rerun()
        import rerun.blueprint as rrb

        self.rr = rr
        self.rec = rr.RecordingStream("mdvio", recording_id=name)
        sinks = []
        if viewer == "spawn":
            self.rec.spawn(connect=False)
            sinks.append(rr.GrpcSink())
        elif viewer is not None:
            _check_listening(viewer)
            sinks.append(rr.GrpcSink(viewer))
        if rrd is not None:
            sinks.append(rr.FileSink(str(rrd)))
        if not sinks:
            raise InputError("the viewer output needs a viewer or an .rrd file")
        self.rec.set_sinks(*sinks, default_blueprint=_blueprint(rrb))
        self.t0_ns: int | None = None
        self.causal: list[np.ndarray] = []
        self.smoothed: list[np.ndarray] = []
        self.last_time: tuple[int, int | None] | None = None
        self.series: dict[str, tuple[list[int], list[int], list[float]]] = {}  # entity -> frames, times, values
        self.frames_since_flush = 0
        self.class_map_scaled = False
        self.color_lut = np.array([CLASS_COLORS[i] for i in range(RERUN_UNKNOWN + 1)], np.uint8)
        self._static_scene()

    def write(self, item: ViewItem | CameraSetup) -> None:
        """Log one record."""
        if isinstance(item, CameraSetup):
            self._camera(item)
        elif isinstance(item, FrameView):
            self._frame(item)
        elif isinstance(item, BackendView):
            self._backend(item)
        elif isinstance(item, EventView):
            self._at(item.t_ns)
            self.rec.log("events", self.rr.TextLog(f"{item.kind}: {item.text}", level="WARN"))
        elif isinstance(item, GroundTruthView):
            strip = self.rr.LineStrips3D([item.p_W], colors=[(200, 200, 200)], labels=[f"ground truth ({item.align})"])
            self.rec.log("world/groundtruth", strip, static=True)
        elif isinstance(item, TrajectoryView):
            self._trajectory(item)
        else:
            raise TypeError(f"unknown view record {type(item).__name__}")

    def close(self) -> None:
        """Send the trajectories' last lines and flush: the file is complete after this."""
        if self.last_time is not None:  # the time context is per thread: close may come from another
            self._at(*self.last_time)
        self._flush_series()
        self._strip("causal", self.causal, force=True)
        self._strip("smoothed", self.smoothed, force=True)
        self.rec.flush(timeout_sec=_FLUSH_TIMEOUT_S)
        self.rec.disconnect()

    def _at(self, t_ns: int, index: int | None = None) -> None:
        if self.t0_ns is None:
            self.t0_ns = int(t_ns)
        self.last_time = (int(t_ns), index)
        self.rec.reset_time()
        self.rec.set_time("time", duration=np.timedelta64(int(t_ns) - self.t0_ns, "ns"))
        if index is not None:
            self.rec.set_time("frame", sequence=index)

    def _static_scene(self) -> None:
        rr = self.rr
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)  # W: z up, gravity along -z
        gravity = rr.Arrows3D(origins=[[0, 0, 0]], vectors=[[0, 0, -1]], labels=["gravity"])
        self.rec.log("world/gravity", gravity, static=True)
        labels: list[tuple[int, str, tuple[int, ...]]] = [(i, n, CLASS_COLORS[i]) for i, n in enumerate(CLASS_NAMES)]
        labels += [(RERUN_UNKNOWN, "unknown", CLASS_COLORS[RERUN_UNKNOWN]), (VOID, "void", (0, 0, 0, 0))]
        self.rec.log(CAMERA, rr.AnnotationContext(labels), static=True)

    def _camera(self, cam: CameraSetup) -> None:
        rr = self.rr
        T = np.asarray(cam.T_B_C, float)
        self.rec.log(CAMERA, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]), static=True)
        pinhole = rr.Pinhole(image_from_camera=cam.K, resolution=[cam.width, cam.height], image_plane_distance=0.5)
        self.rec.log(CAMERA, pinhole, static=True)

    def _frame(self, f: FrameView) -> None:
        rr, rec = self.rr, self.rec
        self._at(f.t_ns, f.index)
        rec.log(f"{CAMERA}/image", rr.EncodedImage(contents=f.jpeg, media_type="image/jpeg"))
        if f.class_map is not None:
            if not self.class_map_scaled:  # sent at the classifier's resolution (1/64 of the pixels for MD-Net)
                (h, w), (map_h, map_w) = f.image.shape, f.class_map.shape
                rec.log(f"{CAMERA}/classes", rr.Transform3D(scale=[w / map_w, h / map_h, 1.0]), static=True)
                self.class_map_scaled = True
            rec.log(f"{CAMERA}/classes", rr.SegmentationImage(f.class_map, opacity=0.35, draw_order=1.0))
        ids = class_ids(f.corners_class)
        colors = self.color_lut[ids]
        kept = np.asarray(f.corners_kept, bool)
        rec.log(
            f"{CAMERA}/corners/kept", rr.Points2D(f.corners_uv[kept], class_ids=ids[kept], radii=3.0, show_labels=False)
        )
        dropped = np.hstack([colors[~kept], np.full((int((~kept).sum()), 1), _DROPPED_ALPHA, np.uint8)])
        rec.log(
            f"{CAMERA}/corners/dropped",
            rr.Points2D(f.corners_uv[~kept], class_ids=ids[~kept], colors=dropped, radii=2.0, show_labels=False),
        )
        if f.tails:
            colors = [_TAIL_RGB] if f.track_class is None else self.color_lut[class_ids(f.track_class)]
            strips = rr.LineStrips2D.from_fields(strips=self._strips(f.tails), colors=colors, radii=0.8)
            rec.log(f"{CAMERA}/tracks", strips)
        else:
            rec.log(f"{CAMERA}/tracks", rr.LineStrips2D([]))
        self._scalar("plots/tracks", f.n_tracks, f.t_ns, f.index)
        for name, n in f.dropped.items():
            self._scalar(f"plots/dropped/{name}", n, f.t_ns, f.index)
        for name, ms in f.stages_ms.items():
            self._scalar(f"plots/stage_ms/{name}", ms, f.t_ns, f.index)
        for what, values in (("gyro", f.imu_gyro), ("accel", f.imu_accel)):
            for axis, column in zip("xyz", np.asarray(values, float).reshape(-1, 3).T, strict=True):
                frames, times, series = self.series.setdefault(f"plots/imu/{what}/{axis}", ([], [], []))
                times += f.imu_t_ns.tolist()
                series += column.tolist()
        self.frames_since_flush += 1
        if self.frames_since_flush >= _SERIES_EVERY:
            self._flush_series()

    def _strips(self, tails: list[np.ndarray]) -> Any:
        """The tails as one Arrow list array (converting a list of arrays costs Rerun ~100 us a strip)."""
        import pyarrow as pa

        flat = np.concatenate(tails).astype(np.float32, copy=False).ravel()
        offsets = np.zeros(len(tails) + 1, np.int32)
        np.cumsum([len(t) for t in tails], out=offsets[1:])
        points = pa.FixedSizeListArray.from_arrays(pa.array(flat), 2)
        return pa.ListArray.from_arrays(pa.array(offsets), points).cast(
            self.rr.components.LineStrip2DBatch._ARROW_DATATYPE
        )

    def _scalar(self, entity: str, value: float, t_ns: int, index: int | None) -> None:
        frames, times, values = self.series.setdefault(entity, ([], [], []))
        if index is not None:
            frames.append(index)
        times.append(int(t_ns))
        values.append(float(value))

    def _flush_series(self) -> None:
        """Send the buffered time series, one column per entity (a series with frame numbers on both timelines)."""
        rr = self.rr
        for entity, (frames, times, values) in self.series.items():
            if not values:
                continue
            assert self.t0_ns is not None  # set by the first frame's _at, before any value
            indexes = [rr.TimeColumn("time", duration=(np.array(times) - self.t0_ns).astype("timedelta64[ns]"))]
            if len(frames) == len(values):
                indexes.append(rr.TimeColumn("frame", sequence=frames))
            self.rec.send_columns(entity, indexes, rr.Scalars.columns(scalars=values))
            for buffered in (frames, times, values):
                buffered.clear()
        self.frames_since_flush = 0

    def _backend(self, b: BackendView) -> None:
        rr, rec = self.rr, self.rec
        for state in b.states:
            self._at(state.t_ns, b.index)
            self._pose("world/body", state)
            self.causal.append(state.T_W_B[:3, 3])
            self._strip("causal", self.causal)
            for what, bias in (("gyro", state.bias_gyro), ("accel", state.bias_accel)):
                for axis, value in zip("xyz", bias, strict=True):
                    self._scalar(f"plots/bias_{what}/{axis}", value, state.t_ns, b.index)
        self._at(b.t_ns, b.index)
        if b.backend_ms is not None:
            self._scalar("plots/backend_ms", b.backend_ms, b.t_ns, b.index)
        if b.points_W is not None:
            rec.log("world/points", rr.Points3D(b.points_W, colors=[(120, 180, 255)], radii=0.02))
        if b.smoothed:
            self.smoothed += [s.T_W_B[:3, 3] for s in b.smoothed]
            self._strip("smoothed", self.smoothed)

    def _pose(self, entity: str, state: StateEstimate) -> None:
        T = np.asarray(state.T_W_B, float)
        self.rec.log(entity, self.rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))

    def _strip(self, name: str, points: list[np.ndarray], force: bool = False) -> None:
        if not points or not (force or len(points) % _STRIP_EVERY == 0):
            return
        color = (255, 140, 0) if name == "causal" else (60, 140, 255)
        self.rec.log(f"world/trajectory/{name}", self.rr.LineStrips3D([np.array(points)], colors=[color]))

    def _trajectory(self, t: TrajectoryView) -> None:
        entity = f"world/trajectories/{t.name}"
        self.rec.log(entity, self.rr.LineStrips3D([t.T_W_B[:, :3, 3]], labels=[t.name]), static=True)
        times = self.rr.TimeColumn("time", duration=(t.t_ns - (self.t0_ns or int(t.t_ns[0]))).astype("timedelta64[ns]"))
        self.rec.send_columns(
            f"{entity}/pose",
            [times],
            self.rr.Transform3D.columns(translation=t.T_W_B[:, :3, 3], mat3x3=t.T_W_B[:, :3, :3]),
        )


def _blueprint(rrb: Any) -> Any:
    """The layout: the 3-D world and the camera side by side, the time series under them."""
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="world", name="world"),
                rrb.Spatial2DView(origin=CAMERA, name="camera"),
            ),
            rrb.Horizontal(
                rrb.TimeSeriesView(origin="plots/tracks", name="tracks a frame"),
                rrb.TimeSeriesView(origin="plots/dropped", name="dropped by the filter"),
                rrb.TimeSeriesView(origin="plots/stage_ms", name="stage ms"),
                rrb.TimeSeriesView(origin="plots/backend_ms", name="backend ms"),
            ),
            row_shares=[3, 1],
        ),
        collapse_panels=True,
    )

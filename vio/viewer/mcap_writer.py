"""A run's view records (`vio.viewer.events`) as an MCAP file in Foxglove's protobuf schemas, for Foxglove Studio.

Topics (schema): `/tf` (FrameTransform: body->camera once, world->body per state), `/mdvio/camera/calibration`
(CameraCalibration, once), `/mdvio/camera/image` (CompressedImage), `/mdvio/camera/corners` (ImageAnnotations:
the corners as POINTS per class, kept and dropped, and the tracks' tails as one LINE_LIST), `/mdvio/pose` and
`/mdvio/pose_smoothed` (PoseInFrame), `/mdvio/points` (SceneUpdate), `/mdvio/events` (Log), `/mdvio/groundtruth`
(SceneUpdate), `/mdvio/trajectory/{name}` (SceneUpdate) and `.../pose` (PoseInFrame).
Every message is logged and published at its record's own stamp (ns, the sequence's clock).

The MCAP and Foxglove packages are the optional extra `mdvio[viz]`: imported when a writer is made."""

from __future__ import annotations

from importlib import import_module
from pathlib import Path
from types import SimpleNamespace
from typing import IO, Any

import numpy as np
from scipy.spatial.transform import Rotation

from mdvio.classes import MOVING, STATIC, UNSTABLE
from mdvio.errors import InputError, OutputError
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

WORLD, BODY, CAMERA = "world", "body", "camera"  # the frame ids (docs/conventions.md: W, B, C)
# RGB per predicted class (0-1); a kept corner is drawn at KEPT_ALPHA, a dropped one at DROPPED_ALPHA and smaller
CLASS_COLORS: dict[int, tuple[float, float, float]] = {
    cls: (r / 255, g / 255, b / 255) for cls, (r, g, b) in CLASS_RGB.items()
}
KEPT_ALPHA, DROPPED_ALPHA = 1.0, 0.4
KEPT_SIZE_PX, DROPPED_SIZE_PX = 5.0, 3.0
TAIL_COLOR = (0.2, 0.8, 1.0, 0.8)
TAIL_WIDTH_PX = 1.5
POINT_SIZE_M = 0.05  # the window's points, as spheres this wide
POINT_COLOR = (1.0, 1.0, 1.0, 0.9)
GROUNDTRUTH_COLOR = (1.0, 0.85, 0.0, 1.0)
TRAJECTORY_COLOR = (0.3, 0.6, 1.0, 1.0)
LINE_WIDTH_PX = 2.0  # trajectories and ground truth, scale-invariant

_SCHEMAS = (  # the Foxglove messages this writer builds, each from its own module
    "CameraCalibration", "Color", "CompressedImage", "FrameTransform", "ImageAnnotations", "LinePrimitive", "Log",
    "Point2", "Point3", "PointsAnnotation", "Pose", "PoseInFrame", "Quaternion", "SceneEntity", "SceneUpdate",
    "SpherePrimitive", "Vector3",
)  # fmt: skip


def _import_foxglove() -> SimpleNamespace:
    """The MCAP writer and the Foxglove message classes, or the one-line error saying how to install them."""
    try:
        from google.protobuf.timestamp_pb2 import Timestamp
        from mcap_protobuf.writer import Writer

        messages = {name: getattr(import_module(f"foxglove_schemas_protobuf.{name}_pb2"), name) for name in _SCHEMAS}
    except ImportError:
        raise InputError("--mcap needs the viewer extra: pip install 'mdvio[viz]'") from None
    return SimpleNamespace(Writer=Writer, Timestamp=Timestamp, **messages)


class McapWriter:
    """A `ViewWriter` (`vio.viewer.run_view`) that writes the records to the MCAP file `path`.

    The camera's calibration and its body->camera transform go out once, at the stamp of the first record after
    the `CameraSetup` (so the file's time range stays the sequence's; time 0 if none follows). Corners are drawn at
    pixel centres: Foxglove's image origin is the top-left pixel's corner, ours (OpenCV) its centre."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._fox = _import_foxglove()
        try:
            self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 (open until close())
        except OSError as err:
            raise OutputError(f"{self.path}: cannot write ({err.strerror})") from None
        self._writer = self._fox.Writer(self._file)
        self._setup: CameraSetup | None = None  # a CameraSetup not written yet
        self._closed = False

    def write(self, item: ViewItem | CameraSetup) -> None:
        """Write one record as its topics' messages (the module docstring lists them)."""
        if self._closed:
            raise ValueError(f"{self.path}: the MCAP writer is closed")
        if isinstance(item, CameraSetup):
            self._setup = item
            return
        if self._setup is not None:
            self._write_setup(self._setup, _first_stamp(item))
            self._setup = None
        if isinstance(item, FrameView):
            self._write_frame(item)
        elif isinstance(item, BackendView):
            self._write_backend(item)
        elif isinstance(item, EventView):
            log = self._fox.Log(timestamp=self._time(item.t_ns), level=self._fox.Log.WARNING, name="mdvio")
            log.message = f"{item.kind}: {item.text}"
            self._put("/mdvio/events", log, item.t_ns)
        elif isinstance(item, GroundTruthView):
            if len(item.t_ns):
                t_ns = int(item.t_ns[0])
                update = self._line_update("groundtruth", item.p_W, t_ns, GROUNDTRUTH_COLOR)
                self._put("/mdvio/groundtruth", update, t_ns)
        elif isinstance(item, TrajectoryView):
            self._write_trajectory(item)
        else:
            raise TypeError(f"not a view record: {type(item).__name__}")

    def close(self) -> None:
        """Write the file's index and footer and close it (complete after this; a second call does nothing)."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._setup is not None:
                self._write_setup(self._setup, 0)
            self._writer.finish()
        except OSError as err:
            raise OutputError(f"{self.path}: cannot write ({err.strerror})") from None
        finally:
            self._file.close()

    # --- one record type each

    def _write_setup(self, setup: CameraSetup, t_ns: int) -> None:
        fox = self._fox
        K = np.asarray(setup.K, float)
        P = np.hstack([K, np.zeros((3, 1))])
        # the frames carry raw pixels and no distortion reaches the view: a pinhole, so the overlay needs none
        calibration = fox.CameraCalibration(
            timestamp=self._time(t_ns),
            frame_id=CAMERA,
            width=int(setup.width),
            height=int(setup.height),
            distortion_model="plumb_bob",
            D=[0.0] * 5,
            K=K.ravel().tolist(),
            R=np.eye(3).ravel().tolist(),
            P=P.ravel().tolist(),
        )
        self._put("/tf", self._transform(BODY, CAMERA, setup.T_B_C, t_ns), t_ns)
        self._put("/mdvio/camera/calibration", calibration, t_ns)

    def _write_frame(self, item: FrameView) -> None:
        fox = self._fox
        if item.jpeg is None:
            raise ValueError(f"frame {item.index} reached the MCAP writer without its JPEG (run_view encodes it)")
        image = fox.CompressedImage(timestamp=self._time(item.t_ns), frame_id=CAMERA, data=item.jpeg, format="jpeg")
        self._put("/mdvio/camera/image", image, item.t_ns)

        annotations = fox.ImageAnnotations()
        uv = np.asarray(item.corners_uv, float).reshape(-1, 2) + 0.5  # to Foxglove's pixel origin (the docstring)
        classes = np.asarray(item.corners_class).reshape(-1)
        kept = np.asarray(item.corners_kept, bool).reshape(-1)
        known = np.isin(classes, [UNSTABLE, MOVING, STATIC])
        classes = np.where(known, classes, UNKNOWN_CLASS)  # any other id counts as unknown, so every corner shows
        for cls, rgb in CLASS_COLORS.items():
            for is_kept in (True, False):
                pts = uv[(classes == cls) & (kept == is_kept)]
                if len(pts):
                    alpha, size = (KEPT_ALPHA, KEPT_SIZE_PX) if is_kept else (DROPPED_ALPHA, DROPPED_SIZE_PX)
                    annotations.points.append(
                        self._points2(item.t_ns, fox.PointsAnnotation.POINTS, pts, (*rgb, alpha), size)
                    )
        # every tail in one LINE_LIST annotation (its segments as point pairs), not one annotation each
        segments = [np.repeat(np.asarray(t, float), 2, axis=0)[1:-1] for t in item.tails if len(t) >= 2]
        if segments:
            pts = np.concatenate(segments) + 0.5
            annotations.points.append(
                self._points2(item.t_ns, fox.PointsAnnotation.LINE_LIST, pts, TAIL_COLOR, TAIL_WIDTH_PX)
            )
        self._put("/mdvio/camera/corners", annotations, item.t_ns)

    def _write_backend(self, item: BackendView) -> None:
        for state in item.states:
            t_ns = int(state.t_ns)
            pose = self._fox.PoseInFrame(timestamp=self._time(t_ns), frame_id=WORLD, pose=self._pose(state.T_W_B))
            self._put("/mdvio/pose", pose, t_ns)
            self._put("/tf", self._transform(WORLD, BODY, state.T_W_B, t_ns), t_ns)
        for state in item.smoothed:
            t_ns = int(state.t_ns)
            pose = self._fox.PoseInFrame(timestamp=self._time(t_ns), frame_id=WORLD, pose=self._pose(state.T_W_B))
            self._put("/mdvio/pose_smoothed", pose, t_ns)
        if item.points_W is not None:
            self._put("/mdvio/points", self._points_update(item.points_W, item.t_ns), item.t_ns)

    def _write_trajectory(self, item: TrajectoryView) -> None:
        if not len(item.t_ns):
            return
        T_W_B = np.asarray(item.T_W_B, float).reshape(-1, 4, 4)
        t0 = int(item.t_ns[0])
        topic = f"/mdvio/trajectory/{item.name}"
        self._put(topic, self._line_update(item.name, T_W_B[:, :3, 3], t0, TRAJECTORY_COLOR), t0)
        for t_ns, T in zip(item.t_ns.tolist(), T_W_B, strict=True):
            pose = self._fox.PoseInFrame(timestamp=self._time(t_ns), frame_id=WORLD, pose=self._pose(T))
            self._put(f"{topic}/pose", pose, int(t_ns))

    # --- message parts

    def _put(self, topic: str, message: Any, t_ns: int) -> None:
        self._writer.write_message(topic, message, log_time=int(t_ns), publish_time=int(t_ns))

    def _time(self, t_ns: int) -> Any:
        stamp = self._fox.Timestamp()
        stamp.FromNanoseconds(int(t_ns))
        return stamp

    def _color(self, rgba: tuple[float, ...]) -> Any:
        r, g, b, a = rgba
        return self._fox.Color(r=r, g=g, b=b, a=a)

    def _pose(self, T: np.ndarray) -> Any:
        T = np.asarray(T, float)
        x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
        px, py, pz = T[:3, 3].tolist()
        return self._fox.Pose(
            position=self._fox.Vector3(x=px, y=py, z=pz),
            orientation=self._fox.Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)),
        )

    def _transform(self, parent: str, child: str, T_parent_child: np.ndarray, t_ns: int) -> Any:
        """Foxglove's FrameTransform is the child's pose in the parent: `T_parent_child` as it is."""
        pose = self._pose(T_parent_child)
        return self._fox.FrameTransform(
            timestamp=self._time(t_ns),
            parent_frame_id=parent,
            child_frame_id=child,
            translation=pose.position,
            rotation=pose.orientation,
        )

    def _points2(self, t_ns: int, kind: int, uv: np.ndarray, rgba: tuple[float, ...], size: float) -> Any:
        fox = self._fox
        color = self._color(rgba)
        annotation = fox.PointsAnnotation(
            timestamp=self._time(t_ns), type=kind, outline_color=color, fill_color=color, thickness=size
        )
        add = annotation.points.add  # in place: half the time of building Point2s and copying them in
        for u, v in uv.tolist():
            add(x=u, y=v)
        return annotation

    def _identity(self) -> Any:
        return self._fox.Pose(orientation=self._fox.Quaternion(w=1.0))  # protobuf's default quaternion is all zeros

    def _line_update(self, entity_id: str, p_W: np.ndarray, t_ns: int, rgba: tuple[float, ...]) -> Any:
        fox = self._fox
        line = fox.LinePrimitive(
            type=fox.LinePrimitive.LINE_STRIP,
            pose=self._identity(),
            thickness=LINE_WIDTH_PX,
            scale_invariant=True,
            points=[fox.Point3(x=x, y=y, z=z) for x, y, z in np.asarray(p_W, float).reshape(-1, 3).tolist()],
            color=self._color(rgba),
        )
        entity = fox.SceneEntity(timestamp=self._time(t_ns), frame_id=WORLD, id=entity_id, lines=[line])
        return fox.SceneUpdate(entities=[entity])

    def _points_update(self, points_W: np.ndarray, t_ns: int) -> Any:
        """The window's points as small spheres (Foxglove draws a sphere list instanced), one entity that each
        keyframe's update replaces."""
        fox = self._fox
        size = fox.Vector3(x=POINT_SIZE_M, y=POINT_SIZE_M, z=POINT_SIZE_M)
        color = self._color(POINT_COLOR)
        spheres = [
            fox.SpherePrimitive(
                pose=fox.Pose(position=fox.Vector3(x=x, y=y, z=z), orientation=fox.Quaternion(w=1.0)),
                size=size,
                color=color,
            )
            for x, y, z in np.asarray(points_W, float).reshape(-1, 3).tolist()
        ]
        entity = fox.SceneEntity(timestamp=self._time(t_ns), frame_id=WORLD, id="window_points", spheres=spheres)
        return fox.SceneUpdate(entities=[entity])


def _first_stamp(item: ViewItem) -> int:
    """A record's (first) stamp, ns: where the camera setup before it is written."""
    if isinstance(item, GroundTruthView | TrajectoryView):
        return int(item.t_ns[0]) if len(item.t_ns) else 0
    return int(item.t_ns)

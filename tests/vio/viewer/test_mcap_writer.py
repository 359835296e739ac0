"""The MCAP writer: each record's topics, schemas and counts, read back with the real mcap reader."""

from collections import Counter

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip("mcap")
pytest.importorskip("mcap_protobuf")
pytest.importorskip("foxglove_schemas_protobuf")

from mcap.reader import make_reader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402

from mdvio.errors import OutputError  # noqa: E402
from mdvio.types import StateEstimate  # noqa: E402
from mdvio.vio.viewer.events import (  # noqa: E402
    BackendView,
    CameraSetup,
    EventView,
    FrameView,
    GroundTruthView,
    TrajectoryView,
)
from mdvio.vio.viewer.mcap_writer import CLASS_COLORS, DROPPED_ALPHA, KEPT_ALPHA, McapWriter  # noqa: E402
from mdvio.vio.viewer.run_view import encode_jpeg  # noqa: E402

T0 = 1_403_636_579_763_555_584  # a EuRoC-like stamp
DT = 50_000_000
N_FRAMES = 5


def _pose(rng):
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T[:3, 3] = rng.normal(size=3)
    return T


def _frame(i, rng):
    n = int(rng.integers(5, 40))
    n_tracks = 4
    return FrameView(
        index=i,
        t_ns=T0 + i * DT,
        image=rng.integers(0, 256, (48, 64), dtype=np.uint8),
        corners_uv=rng.uniform(0, 60, (n, 2)),
        corners_class=rng.integers(-1, 3, n),
        corners_kept=rng.random(n) < 0.5,
        track_ids=np.arange(n_tracks),
        track_uv=rng.uniform(0, 60, (n_tracks, 2)),
        n_tracks=n_tracks,
        dropped={},
        stages_ms={},
        # one single-point tail (a new track): no line yet
        tails=[rng.uniform(0, 60, (k, 2)).astype(np.float32) for k in (1, 2, 5, 10)],
    )


@pytest.fixture
def records():
    rng = np.random.default_rng(7)
    K = np.array([[458.0, 0.0, 367.0], [0.0, 457.0, 248.0], [0.0, 0.0, 1.0]])
    setup = CameraSetup(K=K, width=64, height=48, T_B_C=_pose(rng))
    frames = [_frame(i, rng) for i in range(N_FRAMES)]
    for frame in frames:
        frame.jpeg = encode_jpeg(frame.image)
    backends = []
    for i in range(N_FRAMES):
        t_ns = T0 + i * DT
        state = StateEstimate(t_ns=t_ns, T_W_B=_pose(rng), is_keyframe=i % 2 == 0)
        smoothed = [StateEstimate(t_ns=t_ns - DT, T_W_B=_pose(rng), is_keyframe=True)] if i in (2, 4) else []
        points_W = rng.normal(size=(30, 3)) if i == 2 else None
        backends.append(BackendView(i, t_ns, [state], smoothed, 1.0, points_W))
    event = EventView(t_ns=T0 + 3 * DT, kind="reset", text="tracking lost")
    gt = GroundTruthView(t_ns=T0 + np.arange(20) * DT, p_W=rng.normal(size=(20, 3)))
    return setup, frames, backends, event, gt


def _read(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [
            (schema.name, channel.topic, message, proto)
            for schema, channel, message, proto in reader.iter_decoded_messages()
        ]


def test_records_round_trip(tmp_path, records):
    setup, frames, backends, event, gt = records
    path = tmp_path / "run.mcap"
    writer = McapWriter(path)
    writer.write(setup)
    for frame, backend in zip(frames, backends, strict=True):
        writer.write(frame)
        writer.write(backend)
        if frame.index == 3:
            writer.write(event)
    writer.write(gt)
    writer.close()
    writer.close()  # a second close does nothing

    messages = _read(path)
    counts = Counter(topic for _, topic, _, _ in messages)
    assert counts == {
        "/tf": 1 + N_FRAMES,
        "/mdvio/camera/calibration": 1,
        "/mdvio/camera/image": N_FRAMES,
        "/mdvio/camera/corners": N_FRAMES,
        "/mdvio/pose": N_FRAMES,
        "/mdvio/pose_smoothed": 2,
        "/mdvio/points": 1,
        "/mdvio/events": 1,
        "/mdvio/groundtruth": 1,
    }
    schemas = {topic: name for name, topic, _, _ in messages}
    assert schemas == {
        "/tf": "foxglove.FrameTransform",
        "/mdvio/camera/calibration": "foxglove.CameraCalibration",
        "/mdvio/camera/image": "foxglove.CompressedImage",
        "/mdvio/camera/corners": "foxglove.ImageAnnotations",
        "/mdvio/pose": "foxglove.PoseInFrame",
        "/mdvio/pose_smoothed": "foxglove.PoseInFrame",
        "/mdvio/points": "foxglove.SceneUpdate",
        "/mdvio/events": "foxglove.Log",
        "/mdvio/groundtruth": "foxglove.SceneUpdate",
    }
    by_topic = {}
    for _, topic, message, proto in messages:
        by_topic.setdefault(topic, []).append((message, proto))

    # every message at its record's own stamp; the setup at the first frame's
    for message, proto in by_topic["/mdvio/camera/image"]:
        assert message.log_time == message.publish_time == proto.timestamp.ToNanoseconds()
    calibration_msg, calibration = by_topic["/mdvio/camera/calibration"][0]
    assert calibration_msg.log_time == T0
    assert calibration.frame_id == "camera" and (calibration.width, calibration.height) == (64, 48)
    np.testing.assert_array_equal(np.reshape(calibration.K, (3, 3)), setup.K)
    np.testing.assert_array_equal(np.reshape(calibration.P, (3, 4))[:, :3], setup.K)

    for frame, (_, image) in zip(frames, by_topic["/mdvio/camera/image"], strict=True):
        assert image.format == "jpeg" and image.frame_id == "camera"
        assert image.data == frame.jpeg

    rgb_to_class = {tuple(np.float32(rgb)): cls for cls, rgb in CLASS_COLORS.items()}
    for frame, (_, annotations) in zip(frames, by_topic["/mdvio/camera/corners"], strict=True):
        got = Counter()
        n_tails = 0
        for points in annotations.points:
            if points.type == points.POINTS:
                c = points.outline_color
                cls = rgb_to_class[(np.float32(c.r), np.float32(c.g), np.float32(c.b))]
                kept = np.isclose(c.a, KEPT_ALPHA)
                assert kept or np.isclose(c.a, DROPPED_ALPHA)
                got[cls, bool(kept)] += len(points.points)
            else:  # the tails, as segments
                assert points.type == points.LINE_LIST
                n_tails += len(points.points) // 2
        want = Counter(zip(frame.corners_class.tolist(), frame.corners_kept.tolist(), strict=True))
        assert got == want
        assert sum(got.values()) == len(frame.corners_uv)
        assert sum(n for (_, kept), n in got.items() if kept) == frame.corners_kept.sum()
        assert n_tails == sum(len(tail) - 1 for tail in frame.tails if len(tail) >= 2)

    for backend, (_, pose) in zip(backends, by_topic["/mdvio/pose"], strict=True):
        T = backend.states[0].T_W_B
        assert pose.frame_id == "world"
        p, q = pose.pose.position, pose.pose.orientation
        np.testing.assert_allclose([p.x, p.y, p.z], T[:3, 3], atol=1e-9)
        R = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-9)

    transforms = [tf for _, tf in by_topic["/tf"]]
    assert (transforms[0].parent_frame_id, transforms[0].child_frame_id) == ("body", "camera")
    t = transforms[0].translation
    np.testing.assert_allclose([t.x, t.y, t.z], setup.T_B_C[:3, 3], atol=1e-9)
    assert all((tf.parent_frame_id, tf.child_frame_id) == ("world", "body") for tf in transforms[1:])

    ((_, points),) = by_topic["/mdvio/points"]
    (entity,) = points.entities
    assert entity.id == "window_points" and entity.frame_id == "world"
    got_points = [[s.pose.position.x, s.pose.position.y, s.pose.position.z] for s in entity.spheres]
    np.testing.assert_allclose(got_points, backends[2].points_W, atol=1e-12)

    ((_, log),) = by_topic["/mdvio/events"]
    assert log.message == "reset: tracking lost" and log.level == log.WARNING

    ((gt_msg, gt_update),) = by_topic["/mdvio/groundtruth"]
    assert gt_msg.log_time == T0
    (line,) = gt_update.entities[0].lines
    assert line.type == line.LINE_STRIP and gt_update.entities[0].frame_id == "world"
    np.testing.assert_allclose([[p.x, p.y, p.z] for p in line.points], gt.p_W, atol=1e-12)


def test_close_without_frames_writes_the_setup_at_time_zero(tmp_path, records):
    setup = records[0]
    path = tmp_path / "setup_only.mcap"
    writer = McapWriter(path)
    writer.write(setup)
    writer.close()
    messages = _read(path)
    assert sorted(topic for _, topic, _, _ in messages) == ["/mdvio/camera/calibration", "/tf"]
    assert all(message.log_time == 0 for _, _, message, _ in messages)


def test_trajectory_is_a_line_and_a_pose_per_stamp(tmp_path):
    rng = np.random.default_rng(3)
    T_W_B = np.stack([_pose(rng) for _ in range(6)])
    t_ns = T0 + np.arange(6) * DT
    path = tmp_path / "trajectory.mcap"
    writer = McapWriter(path)
    writer.write(TrajectoryView(name="MH_01/base/causal", t_ns=t_ns, T_W_B=T_W_B))
    writer.close()
    messages = _read(path)
    topic = "/mdvio/trajectory/MH_01/base/causal"
    assert Counter((name, t) for name, t, _, _ in messages) == {
        ("foxglove.SceneUpdate", topic): 1,
        ("foxglove.PoseInFrame", f"{topic}/pose"): 6,
    }
    (line,) = next(proto for _, t, _, proto in messages if t == topic).entities[0].lines
    np.testing.assert_allclose([[p.x, p.y, p.z] for p in line.points], T_W_B[:, :3, 3], atol=1e-12)
    stamps = [message.log_time for _, t, message, _ in messages if t == f"{topic}/pose"]
    assert stamps == t_ns.tolist()


def test_an_unwritable_path_is_an_output_error(tmp_path):
    with pytest.raises(OutputError, match="cannot write"):
        McapWriter(tmp_path / "no_such_folder" / "run.mcap")

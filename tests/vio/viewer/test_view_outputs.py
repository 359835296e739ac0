"""`vio run --rrd / --mcap` and `vio view` as a user runs them: the recordings load back with Rerun's own reader
(its dataframe API) and the mcap reader, hold one image and one pose per frame and the report's corner counts,
and a run that records gives the same trajectory and report as one that does not."""

import json
import shutil
from collections import Counter
from pathlib import Path

import pytest

pytest.importorskip("rerun")
pytest.importorskip("datafusion")
pytest.importorskip("mcap")
pytest.importorskip("foxglove_schemas_protobuf")

import rerun as rr  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402

from mdvio.vio.cli import main  # noqa: E402
from mdvio.vio.viewer.mcap_writer import KEPT_ALPHA  # noqa: E402

CAMERA = "/world/body/camera"
# every run's wall and CPU times differ; the rest of the report must not
TIMING = {"wall_s", "realtime_factor", "stages_ms", "cpu_s"}
BACKEND_TIMING = {"backend_ms_median", "backend_ms_p95", "process_cpu_s"}


def _run(sequence: Path, out: Path, *extra: str) -> dict:
    assert main(["run", "--sequence", str(sequence), "--out", str(out), "--quiet", *extra]) == 0
    return json.loads((out / "report.json").read_text())


def _store(rrd: Path):
    return rr.chunk.RrdReader(rrd).stream().collect()


def _column(store, entity: str, component: str, index: str = "frame") -> list:
    df = store.reader(index=index, contents=entity).to_pandas()
    return [v for v in df[f"{entity}:{component}"] if v is not None]


def _without_timing(report: dict) -> dict:
    report = {k: v for k, v in report.items() if k not in TIMING}
    report["backend"] = {k: v for k, v in report["backend"].items() if k not in BACKEND_TIMING}
    return report


def _mcap_messages(path: Path) -> list:
    with path.open("rb") as f:
        return list(make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())


def _check_rrd(rrd: Path, report: dict) -> None:
    store = _store(rrd)
    entities = {line.split()[0] for line in store.summary().splitlines()}
    for entity in (
        f"{CAMERA}/image",
        f"{CAMERA}/classes",
        f"{CAMERA}/corners/kept",
        f"{CAMERA}/corners/dropped",
        f"{CAMERA}/tracks",
        "/world/body",
        "/world/trajectory/causal",
        "/world/trajectory/smoothed",
        "/world/groundtruth",
        "/world/points",
        "/world/gravity",
        "/plots/tracks",
        "/plots/backend_ms",
        "/plots/stage_ms/mdnet",
        "/plots/imu/gyro/x",
        "/plots/bias_gyro/x",
    ):
        assert entity in entities, entity
    assert len(_column(store, f"{CAMERA}/image", "EncodedImage:blob")) == report["frames_processed"]
    assert len(_column(store, "/world/body", "Transform3D:translation", "time")) == report["poses_written"]
    kept = _column(store, f"{CAMERA}/corners/kept", "Points2D:positions")
    dropped = _column(store, f"{CAMERA}/corners/dropped", "Points2D:positions")
    assert sum(map(len, kept)) == report["frontend"]["corners_kept"]
    assert sum(map(len, kept)) + sum(map(len, dropped)) == report["frontend"]["corners_detected"]
    classified = _column(store, f"{CAMERA}/classes", "SegmentationImage:buffer")
    assert len(classified) == report["frontend"]["classified_frames"]


def _check_mcap(path: Path, report: dict) -> None:
    messages = _mcap_messages(path)
    topics = Counter(m.channel.topic for m in messages)
    assert topics["/mdvio/camera/image"] == report["frames_processed"]
    assert topics["/mdvio/pose"] == report["poses_written"]
    assert topics["/mdvio/pose_smoothed"] == report["smoothed_poses_written"]
    assert topics["/mdvio/groundtruth"] == 1
    schemas = {m.channel.topic: m.schema.name for m in messages}
    assert schemas["/mdvio/camera/image"] == "foxglove.CompressedImage"
    assert schemas["/mdvio/camera/corners"] == "foxglove.ImageAnnotations"
    assert schemas["/mdvio/pose"] == "foxglove.PoseInFrame"
    assert schemas["/tf"] == "foxglove.FrameTransform"
    assert schemas["/mdvio/points"] == "foxglove.SceneUpdate"
    points = [
        (len(a.points), a.fill_color.a == KEPT_ALPHA)
        for m in messages
        if m.channel.topic == "/mdvio/camera/corners"
        for a in m.decoded_message.points
        if a.type == a.POINTS
    ]
    assert sum(n for n, _ in points) == report["frontend"]["corners_detected"]
    assert sum(n for n, kept in points if kept) == report["frontend"]["corners_kept"]
    image = next(m.decoded_message for m in messages if m.channel.topic == "/mdvio/camera/image")
    assert image.format == "jpeg" and image.data[:2] == b"\xff\xd8"


@pytest.fixture(scope="module")
def recorded(synthetic_dynamic_3s, tmp_path_factory) -> tuple[Path, dict]:
    """The 3 s street run with `--rrd` and `--mcap`: (its folder, holding run/, run.rrd and run.mcap; report)."""
    tmp = tmp_path_factory.mktemp("recorded")
    report = _run(synthetic_dynamic_3s, tmp / "run", "--rrd", str(tmp / "run.rrd"), "--mcap", str(tmp / "run.mcap"))
    return tmp, report


def test_a_recorded_run_holds_every_frame_pose_and_corner_of_its_report(recorded):
    tmp, report = recorded
    _check_rrd(tmp / "run.rrd", report)
    _check_mcap(tmp / "run.mcap", report)


def test_recording_changes_neither_the_trajectory_nor_the_report(recorded, synthetic_dynamic_3s, tmp_path):
    tmp, report = recorded
    plain = _run(synthetic_dynamic_3s, tmp_path / "plain")
    for name in ("trajectory.txt", "trajectory_smoothed.txt"):
        assert (tmp / "run" / name).read_bytes() == (tmp_path / "plain" / name).read_bytes()
    assert _without_timing(report) == _without_timing(plain)


def test_vio_view_replays_a_finished_run_with_its_images(recorded, synthetic_dynamic_3s, tmp_path):
    tmp, report = recorded
    rrd = tmp_path / "view.rrd"
    assert main(["view", str(tmp / "run"), "--sequence", str(synthetic_dynamic_3s), "--rrd", str(rrd)]) == 0
    store = _store(rrd)
    assert len(_column(store, f"{CAMERA}/image", "EncodedImage:blob")) == report["frames_processed"]
    assert len(_column(store, "/world/body", "Transform3D:translation", "time")) == report["poses_written"]
    assert "/world/groundtruth " in store.summary()


def test_vio_view_shows_a_batch_folders_runs_side_by_side(recorded, tmp_path):
    """A `vio batch` layout (runs/SEQUENCE/VARIANT/) of two variants: both trajectories, and the ground truth of
    the sequence its reports name, in one recording."""
    tmp, report = recorded
    batch = tmp_path / "batch"
    for variant in ("mdnet-on", "orb-on"):
        shutil.copytree(tmp / "run", batch / "runs" / "dynamic_3s" / variant)
    rrd = tmp_path / "batch.rrd"
    assert main(["view", str(batch), "--rrd", str(rrd)]) == 0
    summary = _store(rrd).summary()
    for name in ("mdnet-on/causal", "mdnet-on/smoothed", "orb-on/causal", "groundtruth"):
        assert f"/world/trajectories/dynamic_3s/{name}" in summary, name
    entity = "/world/trajectories/dynamic_3s/orb-on/causal/pose"
    assert len(_column(_store(rrd), entity, "Transform3D:translation", "time")) == report["poses_written"]


def test_an_existing_recording_is_refused_before_the_run(recorded, synthetic_dynamic_3s, tmp_path, capsys):
    tmp, _ = recorded
    argv = ["run", "--sequence", str(synthetic_dynamic_3s), "--out", str(tmp_path / "o"), "--rrd", str(tmp / "run.rrd")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists" in err[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_10s_street_recorded_matches_its_report_and_the_plain_run(tmp_path):
    """The issue's check on a 10 s street: one image and one pose per frame, the report's corner counts, and the
    same trajectory and report as a run without the recording."""
    from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence

    street = generate_sequence(SynthConfig("dynamic", seed=5, duration_s=10.0), tmp_path / "street", progress=False)
    report = _run(street, tmp_path / "run", "--rrd", str(tmp_path / "run.rrd"), "--mcap", str(tmp_path / "run.mcap"))
    _check_rrd(tmp_path / "run.rrd", report)
    _check_mcap(tmp_path / "run.mcap", report)
    plain = _run(street, tmp_path / "plain")
    assert (tmp_path / "run" / "trajectory.txt").read_bytes() == (tmp_path / "plain" / "trajectory.txt").read_bytes()
    assert _without_timing(report) == _without_timing(plain)

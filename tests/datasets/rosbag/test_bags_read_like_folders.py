"""A ROS bag written from the real EuRoC excerpt reads back as the folder does, lazily, and `vio run` on it gives
the folder run's trajectory; a bag missing a stream is a one-line error naming its topics."""

from __future__ import annotations

import json
import shutil
from types import SimpleNamespace

import numpy as np
import pytest

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.open_sequence import BagTopics, kalibr_beside, open_sequence
from mdvio.datasets.rosbag.images import image_to_gray
from mdvio.datasets.rosbag.recording import BagSequence
from mdvio.datasets.rosbag.writer import BagLayout, write_bag
from mdvio.errors import InputError
from mdvio.eval.trajectory_io import read_trajectory
from mdvio.vio.cli import main
from tests.helpers import shared_path

LAYOUTS = {
    "ros1_image": BagLayout(cams=(0, 1)),
    "ros1_compressed": BagLayout(compressed=True),
    "ros2_mcap": BagLayout(ros2=True, storage="mcap"),
}
RUN_FRAMES = "30"
FAST = ["--classifier", "none", "--descriptor", "orb", "--quiet"]


@pytest.fixture(scope="module")
def excerpt():
    return open_euroc(shared_path("euroc_v101_micro"))


@pytest.fixture(scope="module")
def bags(excerpt, tmp_path_factory) -> SimpleNamespace:
    """The excerpt as each kind of bag (40 frames: enough for the runs), plus its Kalibr files (in a folder of
    their own: beside a bag they would be its calibration)."""
    root = tmp_path_factory.mktemp("bags")
    kalibr = root / "kalibr"
    assert main(["calib", "--from", "euroc", str(excerpt.root), "--to", "kalibr", str(kalibr)]) == 0
    paths = {}
    for name, layout in LAYOUTS.items():
        layout.max_frames = 40
        paths[name] = write_bag(excerpt, root / (name + ("" if layout.ros2 else ".bag")), layout)
    return SimpleNamespace(root=root, paths=paths, calib=kalibr / "camchain-imucam.yaml", imu=kalibr / "imu.yaml")


def _calib_flags(bags) -> list[str]:
    return ["--calib", str(bags.calib), "--imu-calib", str(bags.imu)]


@pytest.mark.parametrize("name", LAYOUTS)
def test_bag_gives_the_folders_frames_imu_and_groundtruth(excerpt, bags, name):
    seq = open_sequence(bags.paths[name], BagTopics(calib=bags.calib, imu_calib=bags.imu))
    assert isinstance(seq, BagSequence) and seq.inputs["image_topic"] == "/cam0/image_raw"
    # the bag names its streams by topic, and has no label images
    assert seq.stream_source("imu0") == f"{bags.paths[name]}: topic /imu0" and seq.labels_dir is None
    np.testing.assert_array_equal(seq.imu.t_ns, excerpt.imu.t_ns)
    np.testing.assert_array_equal(seq.imu.accel, excerpt.imu.accel)
    np.testing.assert_array_equal(seq.groundtruth.t_ns, excerpt.groundtruth.t_ns)
    np.testing.assert_allclose(seq.groundtruth.T_W_B, excerpt.groundtruth.T_W_B, atol=1e-12)
    frames, folder = seq.frames(0), excerpt.frames(0)[:40]
    assert [f.t_ns for f in frames] == [f.t_ns for f in folder]
    for bag_frame, folder_frame in zip(frames, folder, strict=True):
        np.testing.assert_array_equal(bag_frame.load(), folder_frame.load())
    assert frames[0].loader.__self__.restarts == 0  # read front to back once, no seek per frame


def test_bare_mcap_file_reads_as_its_bag_folder(bags):
    mcap = next(bags.paths["ros2_mcap"].glob("*.mcap"))
    seq = open_sequence(mcap, BagTopics(calib=bags.calib))
    assert len(seq.frames(0)) == 40 and seq.frames(0)[7].load().shape == (480, 752)


def test_frames_asked_out_of_order_still_decode_right(excerpt, bags):
    seq = open_sequence(bags.paths["ros1_image"], BagTopics(calib=bags.calib, stereo=True))
    left, right = seq.frames(0), seq.frames(1)
    for frame, folder_frame in ((left[5], excerpt.frames(0)[5]), (right[2], excerpt.frames(1)[2])):
        np.testing.assert_array_equal(frame.load(), folder_frame.load())
    assert left[0].loader.__self__.restarts == 1  # right[2] lies before left[5]: the iterator went back once


def test_image_encodings_become_gray(rng):
    gray = rng.integers(0, 256, (4, 6), dtype=np.uint8)
    bgr = np.dstack([gray, gray, gray])

    def msg(encoding: str, data: np.ndarray, step: int, big: int = 0) -> SimpleNamespace:
        return SimpleNamespace(height=4, width=6, step=step, encoding=encoding, is_bigendian=big, data=data.ravel())

    image = "sensor_msgs/msg/Image"
    padded = np.hstack([gray, np.zeros((4, 2), np.uint8)])  # rows may be longer than the image (step)
    np.testing.assert_array_equal(image_to_gray(msg("mono8", padded, 8), image), gray)
    np.testing.assert_array_equal(image_to_gray(msg("bgr8", bgr, 18), image), gray)
    mono16 = (gray.astype(np.uint16) << 8).astype(">u2")
    np.testing.assert_array_equal(image_to_gray(msg("mono16", mono16.view(np.uint8), 12, big=1), image), gray)
    with pytest.raises(ValueError, match="bayer_rggb8"):
        image_to_gray(msg("bayer_rggb8", gray, 6), image)


@pytest.mark.parametrize(
    ("layout", "extra", "missing"),
    [
        (BagLayout(imu=False), [], "IMU"),
        (BagLayout(cams=()), [], "camera"),
        (BagLayout(), ["--imu-topic", "/imu9"], "--imu-topic /imu9"),
    ],
)
def test_bag_without_a_stream_is_a_one_line_error_listing_its_topics(
    excerpt, bags, tmp_path, capsys, layout, extra, missing
):
    layout.max_frames = 3
    bag = write_bag(excerpt, tmp_path / "partial.bag", layout)
    argv = ["run", "--sequence", str(bag), "--out", str(tmp_path / "out"), *_calib_flags(bags), *extra, *FAST]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and missing in err and "/groundtruth (geometry_msgs/msg/PoseStamped)" in err


def test_bag_without_calibration_is_a_one_line_error(bags, tmp_path, capsys):
    argv = ["run", "--sequence", str(bags.paths["ros2_mcap"]), "--out", str(tmp_path / "out"), *FAST]
    assert main(argv) == 2
    assert "--calib" in capsys.readouterr().err


def test_a_bag_takes_the_kalibr_files_beside_it(excerpt, bags, tmp_path):
    bag = tmp_path / "flight.bag"
    bag.symlink_to(bags.paths["ros1_compressed"])
    shutil.copy(bags.calib, tmp_path / "camchain-imucam.yaml")  # the plain name: used when Kalibr's own is absent
    shutil.copy(bags.calib, tmp_path / "camchain-imucam-flight.yaml")  # the name Kalibr gives its output
    shutil.copy(bags.imu, tmp_path / "imu-flight.yaml")
    assert kalibr_beside(bag, "camchain-imucam") == tmp_path / "camchain-imucam-flight.yaml"
    seq = open_sequence(bag)
    assert seq.inputs["calib"] == str(tmp_path / "camchain-imucam-flight.yaml")
    assert seq.inputs["imu_calib"] == str(tmp_path / "imu-flight.yaml")
    np.testing.assert_array_equal(seq.frames(0)[3].load(), excerpt.frames(0)[3].load())
    (tmp_path / "camchain-imucam-flight.yaml").unlink()
    assert kalibr_beside(bag, "camchain-imucam") == tmp_path / "camchain-imucam.yaml"


def test_folder_refuses_topic_flags(excerpt):
    with pytest.raises(InputError, match="for bags"):
        open_sequence(excerpt.root, BagTopics(imu="/imu0"))


def _run(sequence, out, *flags) -> np.ndarray:
    assert main(["run", "--sequence", str(sequence), "--out", str(out), "--max-frames", RUN_FRAMES, *FAST, *flags]) == 0
    return read_trajectory(out / "trajectory.txt", "tum").p


@pytest.fixture(scope="module")
def folder_run(excerpt, tmp_path_factory):
    out = tmp_path_factory.mktemp("folder_run")
    return _run(excerpt.root, out), json.loads((out / "report.json").read_text())


@pytest.mark.parametrize("name", LAYOUTS)
def test_vio_run_on_a_bag_gives_the_folder_runs_trajectory(bags, folder_run, tmp_path, name):
    positions, report = folder_run
    np.testing.assert_allclose(_run(bags.paths[name], tmp_path, *_calib_flags(bags)), positions, atol=1e-6, rtol=0)
    bag_report = json.loads((tmp_path / "report.json").read_text())
    assert bag_report["inputs"]["groundtruth_topic"] == "/groundtruth"
    assert bag_report["eval"]["se3"]["ate_rmse_m"] == pytest.approx(report["eval"]["se3"]["ate_rmse_m"], abs=1e-9)


def test_stereo_bag_gives_the_folders_stereo_run(excerpt, bags, tmp_path):
    folder = _run(excerpt.root, tmp_path / "folder", "--stereo")
    bag = _run(bags.paths["ros1_image"], tmp_path / "bag", "--stereo", *_calib_flags(bags))
    np.testing.assert_allclose(bag, folder, atol=1e-6, rtol=0)
    report = json.loads((tmp_path / "bag" / "report.json").read_text())
    assert report["stereo"] is True and report["inputs"]["image_topic_right"] == "/cam1/image_raw"

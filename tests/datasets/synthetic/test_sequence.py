"""`vio synth` output on disk: the EuRoC reader reads it, ground truth and labels agree, bytes are seeded."""

from __future__ import annotations

import hashlib
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest

from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0
from mdvio.datasets.euroc.groundtruth import read_groundtruth
from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.labelled.motion_labels import MOTION_LUT
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence
from mdvio.vio.cli import main


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def sequence(tmp_path_factory) -> tuple[Path, SynthConfig]:
    config = SynthConfig(preset="dynamic", seed=5, duration_s=0.5, motion="car", static_start_s=0.2)
    out = tmp_path_factory.mktemp("synth")
    assert main(["synth", "--preset", "dynamic", "--seed", "5", "--duration", "0.5", "--motion", "car",
                 "--static-start", "0.2", "--out", str(out), "--no-progress"]) == 0  # fmt: skip
    return out, config


def test_the_euroc_reader_reads_it(sequence) -> None:
    out, config = sequence
    seq = open_euroc(out)
    frames = seq.frames()
    assert len(frames) == 11 and sum(seq.warnings.values()) == 0
    assert frames[0].load().shape == (480, 752)
    assert seq.imu.t_ns[0] <= frames[0].t_ns and seq.imu.t_ns[-1] >= frames[-1].t_ns
    assert len(seq.imu) == 101
    np.testing.assert_allclose(seq.cam0.T_B_C, EUROC_T_B_C0, atol=1e-12)
    assert seq.imu_sensor.noise == EUROC_IMU_NOISE
    gt = seq.groundtruth
    assert gt.source == "asl" and len(gt) == 101
    traj = make_trajectory(config.motion, 0.5, config.seed, static_start_s=config.static_start_s)
    truth = traj.sample((gt.t_ns - config.t0_ns) * 1e-9)
    np.testing.assert_allclose(gt.T_W_B, truth.T_W_B(), atol=1e-12)
    np.testing.assert_allclose(gt.v_W, truth.v_W, atol=1e-12)
    assert np.abs(gt.bias_accel).max() > 0  # the true (non-zero) biases are written


def test_labels_and_cityscapes_copy_agree(sequence) -> None:
    out, _ = sequence
    seq = open_euroc(out)
    label_files = sorted((out / "mav0" / "cam0" / "labels").glob("*.png"))
    assert [int(p.stem) for p in label_files] == [f.t_ns for f in seq.frames()]
    city = out / "cityscapes"
    images = sorted((city / "leftImg8bit" / "train").glob("*/*_leftImg8bit.png"))
    label_ids = sorted((city / "gtFine" / "train").glob("*/*_gtFine_labelIds.png"))
    assert len(images) == len(label_ids) == 11
    for k in (0, 10):
        motion = cv2.imread(str(label_files[k]), cv2.IMREAD_UNCHANGED)
        ids = cv2.imread(str(label_ids[k]), cv2.IMREAD_UNCHANGED)
        assert set(np.unique(motion)) <= {0, 1, 2, 255}
        np.testing.assert_array_equal(MOTION_LUT[ids], motion)
        np.testing.assert_array_equal(cv2.imread(str(images[k]), cv2.IMREAD_GRAYSCALE), seq.frames()[k].load())


def test_tum_copy_matches_the_ground_truth(sequence) -> None:
    out, config = sequence
    rows = np.loadtxt(out / "groundtruth.txt")
    assert rows.shape == (11, 8)
    seq = open_euroc(out)
    t_ns = np.array([f.t_ns for f in seq.frames()])
    np.testing.assert_allclose(rows[:, 0], t_ns * 1e-9, rtol=0, atol=1e-6)
    gt_rows = np.searchsorted(seq.groundtruth.t_ns, t_ns)
    np.testing.assert_allclose(rows[:, 1:4], seq.groundtruth.T_W_B[gt_rows, :3, 3], atol=1e-12)


@pytest.mark.slow
def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path) -> None:
    digests = []
    for name, seed in (("a", 7), ("b", 7), ("c", 8)):
        config = SynthConfig(preset="dynamic", seed=seed, duration_s=0.1)
        digests.append(_digest(generate_sequence(config, tmp_path / name, progress=False)))
    assert digests[0] == digests[1]
    mav0 = [k for k in digests[0] if k.startswith("mav0")]  # cityscapes/ names hold the seed
    assert len(mav0) == 14 and all(k in digests[2] for k in mav0)  # 3 frames: 3 images, 3 labels, 3 moving_now, 5 other
    same = sorted(k for k in mav0 if digests[0][k] == digests[2][k])
    assert same == ["mav0/cam0/data.csv", "mav0/cam0/sensor.yaml", "mav0/imu0/sensor.yaml"]


def test_bad_flags_and_existing_output_give_one_clear_error(tmp_path, capsys) -> None:
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    cases = [
        (["--preset", "rainy"], "--preset"),
        (["--motion", "boat"], "--motion"),
        (["--duration", "-1"], "--duration"),
        (["--duration", "inf"], "--duration"),
        (["--duration", "nan"], "--duration"),
        (["--static-start", "nan", "--duration", "0.1"], "--static-start"),
        (["--distortion", "fisheye", "--duration", "0.1"], "--distortion"),
    ]
    for extra, flag in cases:
        assert main(["synth", "--out", str(tmp_path / "new"), "--no-progress", *extra]) == 2
        assert flag in capsys.readouterr().err
    assert main(["synth", "--out", str(tmp_path / "full"), "--duration", "0.1", "--no-progress"]) == 2
    assert "--overwrite" in capsys.readouterr().err


def test_overwrite_over_a_longer_sequence_leaves_no_frame_of_it(tmp_path) -> None:
    out, keep = tmp_path / "seq", tmp_path / "seq" / "notes.txt"
    argv = ["synth", "--out", str(out), "--no-progress", "--cityscapes-every", "0"]
    assert main([*argv, "--duration", "0.5"]) == 0
    keep.write_text("the user's own file")
    assert main([*argv, "--duration", "0.2", "--overwrite"]) == 0
    seq = open_euroc(out)
    stamps = {f"{f.t_ns}.png" for f in seq.frames()}
    for folder in ("cam0/data", "cam1/data", "cam0/labels"):
        written = {p.name for p in (out / "mav0" / folder).glob("*.png")}
        assert written <= stamps, f"{folder}: frames of the older sequence left behind"
    assert len(stamps) == 5 and keep.read_text() == "the user's own file"


def test_loop_preset_ends_where_it_started(tmp_path) -> None:
    config = SynthConfig(preset="loop", seed=2, duration_s=1.5, motion="mav", cityscapes_every=0)
    # a block in 1.5 s is beyond any real IMU (the streams' checks refuse it): read only the ground truth
    gt = read_groundtruth(generate_sequence(config, tmp_path, progress=False) / "mav0", Counter())
    assert gt is not None
    np.testing.assert_allclose(gt.T_W_B[-1], gt.T_W_B[0], atol=1e-9)
    assert np.linalg.norm(gt.T_W_B[len(gt) // 2, :3, 3] - gt.T_W_B[0, :3, 3]) > 10.0  # it went round the block
    assert not (tmp_path / "cityscapes").exists()

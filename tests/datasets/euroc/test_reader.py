"""The EuRoC/ASL reader on the real excerpt, and on small copies of it corrupted the ways real logs are."""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mdvio.calib.euroc_yaml import read_euroc_camera_yaml
from mdvio.datasets.euroc.reader import open_euroc
from mdvio.errors import InputError
from tests.helpers import shared_path

N_MINI_FRAMES = 8
N_MINI_IMU = 200  # 1 s at 200 Hz: covers the 8 frames (0.35 s)


@pytest.fixture(scope="module")
def real():
    return open_euroc(shared_path("euroc_v101_micro"))


def test_real_excerpt_frames(real):
    frames = real.frames(0)
    assert len(frames) == 95
    t_ns = np.array([f.t_ns for f in frames])
    assert np.all(np.diff(t_ns) > 0)
    np.testing.assert_allclose(np.diff(t_ns) * 1e-9, 0.05, atol=1e-3)  # 20 Hz
    for frame in (frames[0], frames[-1]):
        img = frame.load()
        assert img.shape == (480, 752) and img.dtype == np.uint8 and img.std() > 10


def test_a_folder_names_its_csv_files_and_label_folder(real):
    mav0 = shared_path("euroc_v101_micro") / "mav0"
    assert real.where == mav0 and real.stream_source("imu0") == str(mav0 / "imu0" / "data.csv")
    # the folder keeps label images under cam0/labels; the real excerpt has none
    assert real.labels_path == mav0 / "cam0" / "labels" and real.labels_dir is None
    with pytest.raises(InputError, match="no cam2"):
        real.camera(2)


def test_real_excerpt_calibration_equals_yaml(real):
    mav0 = shared_path("euroc_v101_micro", "mav0")
    for sensor, name in ((real.cam0, "cam0"), (real.cam1, "cam1")):
        ref = read_euroc_camera_yaml(mav0 / name / "sensor.yaml")
        assert sensor.camera.intrinsics == ref.camera.intrinsics
        np.testing.assert_array_equal(sensor.camera.dist, ref.camera.dist)
        np.testing.assert_array_equal(sensor.T_B_C, ref.T_B_C)
        assert sensor.camera.resolution == (752, 480) and sensor.name == name


def test_real_excerpt_imu_kept_whole_and_covers_frames(real):
    frames = real.frames(0)
    t_s = (real.imu.t_ns - real.imu.t_ns[0]) * 1e-9
    assert len(real.imu) == 29120  # every row of imu0/data.csv: the reader does not crop
    assert t_s[-1] > 140.0
    assert real.imu.t_ns[0] <= frames[0].t_ns and real.imu.t_ns[-1] >= frames[-1].t_ns
    np.testing.assert_allclose(np.median(np.diff(t_s)), 0.005, atol=1e-6)
    assert "cam0.frame_outside_imu" not in real.warnings


def test_real_excerpt_cam1_rows_without_images_are_skipped(real):
    # cam1/data.csv of the excerpt lists 99 rows for 95 files
    assert len(real.frames(1)) == 95
    assert real.warnings["cam1.missing_image"] == 4


def test_real_excerpt_groundtruth_matches_gravity(real):
    gt = real.groundtruth
    assert gt is not None and gt.source == "tum" and len(gt) == 95
    assert abs(gt.t_ns[0] - real.frames(0)[0].t_ns) < 10_000  # TUM's 5 decimals of a second
    path_length = np.linalg.norm(np.diff(gt.T_W_B[:, :3, 3], axis=0), axis=1).sum()
    assert 0.01 < path_length < 0.025  # the MAV stands still with its motors on: 1.7 cm in all
    # at rest the specific force points up in the world: checks the quaternion order and the frame convention
    window = real.imu.between(int(gt.t_ns[0]), int(gt.t_ns[-1]))
    f_W = np.einsum("ij,nj->ni", gt.T_W_B[0, :3, :3], window.accel).mean(axis=0)
    angle_deg = np.degrees(np.arccos(f_W[2] / np.linalg.norm(f_W)))
    assert angle_deg < 2.0 and abs(np.linalg.norm(f_W) - 9.81) < 0.3


def test_mav0_itself_can_be_given():
    sequence = open_euroc(shared_path("euroc_v101_micro", "mav0"))
    assert sequence.root == shared_path("euroc_v101_micro")
    assert len(sequence.frames()) == 95


# --- small corrupted copies ---


def make_mini(tmp_path: Path, with_tum_gt: bool = False) -> Path:
    """A copy of the first frames and IMU samples of the excerpt, cam0 and imu0 only, no ground truth."""
    src = shared_path("euroc_v101_micro", "mav0")
    mav0 = tmp_path / "seq" / "mav0"
    (mav0 / "cam0" / "data").mkdir(parents=True)
    (mav0 / "imu0").mkdir()
    shutil.copy(src / "cam0" / "sensor.yaml", mav0 / "cam0")
    shutil.copy(src / "imu0" / "sensor.yaml", mav0 / "imu0")
    cam_lines = (src / "cam0" / "data.csv").read_text().splitlines()[: N_MINI_FRAMES + 1]
    (mav0 / "cam0" / "data.csv").write_text("\n".join(cam_lines) + "\n")
    for line in cam_lines[1:]:
        shutil.copy(src / "cam0" / "data" / line.split(",")[1], mav0 / "cam0" / "data")
    imu_lines = (src / "imu0" / "data.csv").read_text().splitlines()[: N_MINI_IMU + 1]
    (mav0 / "imu0" / "data.csv").write_text("\n".join(imu_lines) + "\n")
    if with_tum_gt:
        shutil.copy(src.parent / "groundtruth.txt", mav0.parent)
    return mav0


def edit_csv(path: Path, edit) -> None:
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")


def test_mini_copy_is_clean(tmp_path):
    sequence = open_euroc(make_mini(tmp_path).parent)
    assert len(sequence.frames()) == N_MINI_FRAMES and len(sequence.imu) == N_MINI_IMU
    assert sequence.cam1 is None and sequence.groundtruth is None
    assert sequence.warnings == {}
    with pytest.raises(InputError, match="no cam1"):
        sequence.frames(1)


def test_missing_image_is_skipped(tmp_path):
    mav0 = make_mini(tmp_path)
    gone = sorted((mav0 / "cam0" / "data").iterdir())[3]
    gone.unlink()
    sequence = open_euroc(mav0)
    assert len(sequence.frames()) == N_MINI_FRAMES - 1
    assert gone.name not in {Path(f.path).name for f in sequence.frames()}
    assert sequence.warnings == {"cam0.missing_image": 1}


@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty"])
def test_undecodable_image_loads_as_none(damage, tmp_path):
    mav0 = make_mini(tmp_path)
    bad = sorted((mav0 / "cam0" / "data").iterdir())[2]
    data = bad.read_bytes()
    bad.write_bytes({"garbage": b"not a png" * 100, "truncated": data[: len(data) // 2], "empty": b""}[damage])
    frames = open_euroc(mav0).frames()
    assert len(frames) == N_MINI_FRAMES
    loaded = [f.load() for f in frames]
    assert loaded[2] is None
    assert all(img is not None and img.shape == (480, 752) for i, img in enumerate(loaded) if i != 2)


def test_duplicate_and_backwards_frame_timestamps(tmp_path):
    mav0 = make_mini(tmp_path)
    # rows: header, f0..f7. Repeat f2 right after itself, and put f1 again after f5
    edit_csv(mav0 / "cam0" / "data.csv", lambda lines: lines[:4] + [lines[3]] + lines[4:7] + [lines[2]] + lines[7:])
    sequence = open_euroc(mav0)
    t_ns = [f.t_ns for f in sequence.frames()]
    assert len(t_ns) == N_MINI_FRAMES and np.all(np.diff(t_ns) > 0)
    assert sequence.warnings == {"cam0.duplicate_timestamp": 1, "cam0.backwards_timestamp": 1}


def test_imu_nan_backwards_duplicate_and_malformed_rows(tmp_path):
    mav0 = make_mini(tmp_path)
    original = open_euroc(mav0).imu

    def corrupt(lines):
        lines = list(lines)
        stamp, *values = lines[11].split(",")
        lines[11] = ",".join([stamp, "nan", *values[1:]])  # sample 10
        lines[21] = ",".join([lines[21].split(",")[0], *["NaN"] * 6])  # sample 20
        lines.insert(31, lines[5])  # sample 4 again, after sample 29: backwards
        lines.insert(41, lines[40])  # an exact duplicate
        lines.insert(51, "1403715273,oops")  # too few fields
        lines.insert(52, "1403715273x,1,2,3,4,5,6")  # bad timestamp
        return lines

    edit_csv(mav0 / "imu0" / "data.csv", corrupt)
    sequence = open_euroc(mav0)
    assert sequence.warnings == {
        "imu0.nan_row": 2,
        "imu0.backwards_timestamp": 1,
        "imu0.duplicate_timestamp": 1,
        "imu0.malformed_row": 2,
    }
    imu = sequence.imu
    assert len(imu) == N_MINI_IMU - 2 and np.all(np.diff(imu.t_ns) > 0)
    assert np.all(np.isfinite(imu.gyro)) and np.all(np.isfinite(imu.accel))
    kept = np.isin(original.t_ns, imu.t_ns)
    assert np.flatnonzero(~kept).tolist() == [10, 20]
    np.testing.assert_array_equal(imu.accel, original.accel[kept])


def test_warnings_logged_once_per_kind(tmp_path, caplog):
    mav0 = make_mini(tmp_path)
    for image in sorted((mav0 / "cam0" / "data").iterdir())[:3]:
        image.unlink()
    with caplog.at_level(logging.WARNING, logger="mdvio.datasets.euroc.reader"):
        open_euroc(mav0)
    messages = [r.getMessage() for r in caplog.records if "cam0.missing_image" in r.getMessage()]
    assert len(messages) == 1 and messages[0].endswith("x 3")


def test_frames_outside_imu_are_counted(tmp_path):
    mav0 = make_mini(tmp_path)
    edit_csv(mav0 / "imu0" / "data.csv", lambda lines: lines[:1] + lines[30:])  # IMU starts after frame 2
    sequence = open_euroc(mav0)
    assert len(sequence.frames()) == N_MINI_FRAMES  # kept: the pipeline decides
    assert sequence.warnings == {"cam0.frame_outside_imu": 3}


def test_tum_groundtruth_beside_mav0(tmp_path):
    sequence = open_euroc(make_mini(tmp_path, with_tum_gt=True))
    gt = sequence.groundtruth
    assert gt.source == "tum" and len(gt) == 95
    assert gt.t_ns[0] == 1403715273262140000  # exact decimal seconds, no float rounding
    assert np.isnan(gt.bias_gyro).all()
    assert sequence.warnings == {"groundtruth.from_tum": 1}


def test_asl_groundtruth_quaternion_is_w_first(tmp_path, rng):
    mav0 = make_mini(tmp_path, with_tum_gt=True)  # ASL data.csv must win over the TUM file
    gt_dir = mav0 / "state_groundtruth_estimate0"
    gt_dir.mkdir()
    shutil.copy(shared_path("euroc_v101_micro", "mav0", "state_groundtruth_estimate0", "sensor.yaml"), gt_dir)
    rotations = Rotation.random(5, random_state=7)
    p_W, v_W, biases = rng.normal(size=(5, 3)), rng.normal(size=(5, 3)), rng.normal(size=(5, 6)) * 0.01
    t_ns = 1403715273262142976 + np.arange(5) * 5_000_000
    rows = ["#timestamp, p_RS_R_x [m], ..., q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], v_RS_R_x, ..."]
    for i in range(5):
        x, y, z, w = rotations[i].as_quat()
        values = [*p_W[i], w, x, y, z, *v_W[i], *biases[i]]
        rows.append(",".join([str(t_ns[i]), *(repr(float(v)) for v in values)]))
    (gt_dir / "data.csv").write_text("\n".join(rows) + "\n")
    sequence = open_euroc(mav0)
    gt = sequence.groundtruth
    assert gt.source == "asl" and sequence.warnings == {}
    np.testing.assert_array_equal(gt.t_ns, t_ns)
    np.testing.assert_allclose(gt.T_W_B[:, :3, :3], rotations.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(gt.T_W_B[:, :3, 3], p_W, atol=1e-12)
    np.testing.assert_allclose(gt.v_W, v_W, atol=1e-12)
    np.testing.assert_allclose(np.hstack([gt.bias_gyro, gt.bias_accel]), biases, atol=1e-12)


@pytest.mark.parametrize("folder", ["cam0", "imu0"])
def test_missing_sensor_folder(folder, tmp_path):
    mav0 = make_mini(tmp_path)
    shutil.rmtree(mav0 / folder)
    with pytest.raises(InputError, match=rf"mav0/{folder}: missing"):
        open_euroc(mav0)


def test_malformed_sensor_yaml_names_file_and_field(tmp_path):
    mav0 = make_mini(tmp_path)
    yaml_path = mav0 / "cam0" / "sensor.yaml"
    yaml_path.write_text(yaml_path.read_text().replace("intrinsics:", "intrinsic:"))
    with pytest.raises(InputError, match=r"cam0/sensor\.yaml: missing field 'intrinsics'"):
        open_euroc(mav0)


def test_missing_data_csv_and_empty_stream(tmp_path):
    mav0 = make_mini(tmp_path)
    (mav0 / "imu0" / "data.csv").write_text("#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n")
    with pytest.raises(InputError, match=r"imu0/data\.csv: fewer than 2 usable IMU samples"):
        open_euroc(mav0)
    (mav0 / "imu0" / "data.csv").unlink()
    with pytest.raises(InputError, match=r"imu0/data\.csv: cannot read"):
        open_euroc(mav0)


def test_not_a_sequence(tmp_path):
    with pytest.raises(InputError, match="no mav0/ folder"):
        open_euroc(tmp_path)

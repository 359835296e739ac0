"""Frames of a size the calibration does not give: one mid-sequence is skipped and counted; a sequence that
starts at another size is a one-line error, exit 2."""

import json
import shutil

import cv2

from mdvio.vio.cli import main

ORACLE = ["--classifier", "oracle", "--descriptor", "orb", "--quiet"]


def _copy(sequence, tmp_path):
    copy = tmp_path / "seq"
    shutil.copytree(sequence, copy)
    return copy, sorted((copy / "mav0" / "cam0" / "data").glob("*.png"))


def _shrink(path):
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    cv2.imwrite(str(path), cv2.resize(image, (image.shape[1] // 2, image.shape[0] // 2)))


def test_one_odd_frame_mid_sequence_is_skipped_and_counted(synthetic_dynamic_3s, tmp_path):
    copy, frames = _copy(synthetic_dynamic_3s, tmp_path)
    _shrink(frames[len(frames) // 2])
    assert main(["run", "--sequence", str(copy), "--out", str(tmp_path / "run"), *ORACLE]) == 0
    report = json.loads((tmp_path / "run" / "report.json").read_text())
    assert report["wrong_size_images"] == 1
    assert report["poses_written"] > len(frames) // 2


def test_a_sequence_at_another_size_than_its_calibration_is_one_line(synthetic_dynamic_3s, tmp_path, capsys):
    copy, frames = _copy(synthetic_dynamic_3s, tmp_path)
    _shrink(frames[0])
    assert main(["run", "--sequence", str(copy), "--out", str(tmp_path / "run"), *ORACLE]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "calibration" in err

"""`vio classify` on real street frames: class images at full size, overlays, scores, and its user errors."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.rosbag.writer import BagLayout, write_bag
from mdvio.frontend.classifiers import MDNetClassifier
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.fast import config_corners
from mdvio.frontend.motion_filter import static_mask
from mdvio.frontend.weights import load_mdnet
from mdvio.vio.cli import main
from tests.helpers import shared_path

NAMES = ("0016E5_07959", "0016E5_08031", "0016E5_08159")


def _camvid_subset(tmp_path):
    root = shared_path("camvid")
    images, labels = tmp_path / "images", tmp_path / "labels"
    images.mkdir()
    labels.mkdir()
    for name in NAMES:
        shutil.copy(root / "val" / f"{name}.png", images)
        shutil.copy(root / "valannot" / f"{name}.png", labels)
    return images, labels


def test_writes_class_ids_and_overlays_at_full_size_and_scores_labels(tmp_path, capsys):
    images, labels = _camvid_subset(tmp_path)
    out = tmp_path / "out"
    argv = ["classify", "--images", str(images), "--out", str(out), "--labels", str(labels), "--class-map", "camvid"]
    assert main([*argv, "--no-progress"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("vio classify: 3 images: pixels unstable") and "IoU unstable" in line
    summary = json.loads((out / "summary.json").read_text())
    assert summary["images"] == 3 and abs(sum(summary["pixel_share"].values()) - 1.0) < 1e-3
    assert 0.0 <= summary["iou"]["mean"] <= 100.0 and len(summary["confusion_true_by_predicted"]) == 3
    assert 0.0 <= summary["iou_argmax"]["mean"] <= 100.0
    for name in NAMES:
        classes = cv2.imread(str(out / f"{name}.png"), cv2.IMREAD_UNCHANGED)
        overlay = cv2.imread(str(out / f"{name}_overlay.png"), cv2.IMREAD_COLOR)
        assert classes.shape == (360, 480) and set(np.unique(classes)) <= {0, 1, 2}
        assert overlay.shape == (360, 480, 3)
    # the corners the filter keeps (argmax static) lie on pixels the class image calls static
    gray = cv2.imread(str(images / f"{NAMES[0]}.png"), cv2.IMREAD_GRAYSCALE)
    cfg = FrontendConfig()
    uv = config_corners(gray, cfg)
    kept = uv[
        static_mask(MDNetClassifier(load_mdnet()).analyse(gray).class_probs_at(uv), FrontendConfig().filter.drop_rule)
    ]
    classes = cv2.imread(str(out / f"{NAMES[0]}.png"), cv2.IMREAD_UNCHANGED)
    cols, rows = np.rint(kept).astype(int).T
    assert len(kept) == summary["per_image"][NAMES[0]]["kept"] and np.all(classes[rows, cols] == 2)


def test_an_undecodable_image_is_skipped_and_counted(tmp_path, capsys):
    images, _ = _camvid_subset(tmp_path)
    (images / "broken.png").write_bytes(b"not a png")
    assert main(["classify", "--images", str(images), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["skipped"] == ["broken"]
    assert "3 images" in capsys.readouterr().out


def test_a_folder_where_no_image_decodes_is_an_error_not_an_empty_success(tmp_path, capsys):
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "a.png").write_bytes(b"not a png")
    assert main(["classify", "--images", str(broken), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "none of the 1 images decodes" in capsys.readouterr().err


def test_bad_inputs_are_one_line_errors(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["classify", "--images", str(empty), "--out", str(tmp_path / "o")]) == 2
    assert "no image files" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert main(["classify", "--images", str(empty), "--out", str(tmp_path / "file")]) == 2
    assert "is not a folder" in capsys.readouterr().err


def test_belief_draws_which_tracks_the_estimator_used(synthetic_dynamic_3s, tmp_path, capsys):
    config = tmp_path / "c.yaml"
    config.write_text("run:\n  classifier: oracle\nfrontend:\n  descriptor: orb\n")
    out = tmp_path / "belief"
    argv = ["classify", "--sequence", str(synthetic_dynamic_3s), "--belief", "--config", str(config), "--out", str(out)]
    assert main([*argv, "--no-progress"]) == 0
    summary = json.loads((out / "belief_summary.json").read_text())
    frames = sorted((synthetic_dynamic_3s / "mav0" / "cam0" / "data").glob("*.png"))
    assert summary["frames_drawn"] == len(frames)
    assert cv2.imread(str(out / f"{frames[-1].stem}_belief.png")).shape == (480, 752, 3)
    # the class oracle calls parked cars moving: their tracks are held out until their geometry lets them in
    assert 0.5 < summary["observations_used"] < 1.0 and 0 < summary["tracks_static_at_end"] <= 1.0
    assert json.loads((out / "run" / "report.json").read_text())["status"] == "ok"
    assert "believed static" in capsys.readouterr().out


def test_belief_on_the_real_standing_mav_believes_nearly_every_track_static(tmp_path):
    """Nothing moves in the real EuRoC excerpt, and the camera stands: MD-Net's doubtful tracks earn their place
    without parallax (a standing camera leaves no mover a static fit)."""
    out = tmp_path / "belief"
    assert main(["classify", "--sequence", str(shared_path("euroc_v101_micro")), "--belief", "--out", str(out)]) == 0
    summary = json.loads((out / "belief_summary.json").read_text())
    assert summary["tracks_static_at_end"] >= 0.97
    assert json.loads((out / "run" / "report.json").read_text())["status"] == "ok"


def test_belief_reads_a_bag_like_a_folder(synthetic_dynamic_3s, tmp_path, capsys):
    # the street as a ROS 1 bag, its calibration as Kalibr files beside it (what a bag user has)
    assert main(["calib", "--from", "euroc", str(synthetic_dynamic_3s), "--to", "kalibr", str(tmp_path)]) == 0
    bag = write_bag(open_euroc(synthetic_dynamic_3s), tmp_path / "street.bag", BagLayout())
    config = tmp_path / "c.yaml"
    config.write_text("run:\n  classifier: none\nfrontend:\n  descriptor: orb\n")
    out = tmp_path / "belief"
    argv = ["classify", "--sequence", str(bag), "--belief", "--config", str(config), "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    summary = json.loads((out / "belief_summary.json").read_text())
    assert summary["frames_drawn"] == 61 and summary["tracks"] > 0
    assert len(list(out.glob("*_belief.png"))) == 61
    assert "believed static" in capsys.readouterr().out


def test_belief_needs_a_sequence(tmp_path, capsys):
    images = tmp_path / "images"
    images.mkdir()
    cv2.imwrite(str(images / "a.png"), np.zeros((64, 64), np.uint8))
    assert main(["classify", "--images", str(images), "--belief", "--out", str(tmp_path / "o")]) == 2
    assert "--belief needs --sequence" in capsys.readouterr().err

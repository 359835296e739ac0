"""The motion oracle: classes from the synthetic truth of motion (`moving_now`), not from the class labels."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from mdvio.calib.euroc_yaml import read_euroc_camera_yaml
from mdvio.classes import MOVING, STATIC, UNSTABLE, VOID
from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence
from mdvio.errors import InputError, MdvioError
from mdvio.frontend.classifiers import LabelOracle, MotionOracle
from mdvio.frontend.config import CLASSIFIERS, FrontendConfig
from mdvio.frontend.frontend import build_frontend, make_classifier
from mdvio.tunables import replaced
from mdvio.vio.cli import main

T_NS = 100


def _write(cam, t_ns: int = T_NS, shape=(60, 80)) -> tuple[np.ndarray, np.ndarray]:
    """labels: static left, moving right, unstable top strip, void bottom-left corner; moving_now: 1 on the
    right's upper half and on a static block on the left (a billboard truck), 0 elsewhere, 255 where void."""
    labels = np.full(shape, STATIC, np.uint8)
    labels[:, 40:] = MOVING
    labels[:10, :] = UNSTABLE
    labels[50:, :20] = VOID
    moving = np.zeros(shape, np.uint8)
    moving[10:30, 40:] = 1  # a car driving; below it a parked one
    moving[20:40, 5:25] = 1  # static-looking, moving
    moving[labels == VOID] = VOID
    for sub, image in (("labels", labels), ("moving_now", moving)):
        (cam / sub).mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(cam / sub / f"{t_ns}.png"), image)
    return labels, moving


def test_moving_where_it_moves_else_unstable_or_static(tmp_path) -> None:
    _write(tmp_path)
    oracle = MotionOracle(tmp_path / "labels")
    assert oracle.name == "motion-oracle" and oracle.probabilistic is False
    uv = np.array([[60, 20], [60, 45], [15, 30], [30, 5], [10, 55], [30, 45], [40, 20], [25, 30]], float)
    probs = oracle.analyse(np.zeros((60, 80), np.uint8), T_NS).class_probs_at(uv)
    np.testing.assert_allclose(probs[0], [0, 1, 0])  # driving car
    np.testing.assert_allclose(probs[1], [0, 0, 1])  # parked car: static to the motion oracle
    np.testing.assert_allclose(probs[2], [0, 1, 0])  # static-looking mover
    np.testing.assert_allclose(probs[3], [1, 0, 0])  # unstable
    np.testing.assert_allclose(probs[4], [1 / 3] * 3)  # all void: uncertain, as the label oracle
    np.testing.assert_allclose(probs[5], [0, 0, 1])  # static and still
    np.testing.assert_allclose(probs[6], [0, 15 / 25, 10 / 25])  # the same 5x5 window shares as LabelOracle
    np.testing.assert_allclose(probs[7], [0, 10 / 25, 15 / 25])
    classes = LabelOracle(tmp_path / "labels").analyse(np.zeros((60, 80), np.uint8), T_NS).class_probs_at(uv)
    assert classes[1].argmax() == MOVING and classes[2].argmax() == STATIC  # what appearance says instead
    assert oracle.analyse(np.zeros((60, 80), np.uint8), T_NS).class_probs_at(np.zeros((0, 2))).shape == (0, 3)


def test_void_in_moving_now_is_void(tmp_path) -> None:
    _, moving = _write(tmp_path)
    moving[:, 70:] = VOID
    cv2.imwrite(str(tmp_path / "moving_now" / f"{T_NS}.png"), moving)
    probs = MotionOracle(tmp_path / "labels", radius_px=1).analyse(np.zeros((60, 80), np.uint8), T_NS)
    np.testing.assert_allclose(probs.class_probs_at(np.array([[75.0, 45.0]])), [[1 / 3] * 3])


def test_errors_name_the_folder_or_file(tmp_path) -> None:
    _write(tmp_path)
    with pytest.raises(InputError, match="label folder not found"):
        MotionOracle(tmp_path / "nope")
    (tmp_path / "alone" / "labels").mkdir(parents=True)
    with pytest.raises(InputError, match="moving_now"):
        MotionOracle(tmp_path / "alone" / "labels")
    oracle = MotionOracle(tmp_path / "labels")
    cv2.imwrite(str(tmp_path / "labels" / "7.png"), np.zeros((60, 80), np.uint8))
    with pytest.raises(InputError, match="moving_now"):
        oracle.analyse(np.zeros((60, 80), np.uint8), 7)  # labels there, moving_now missing
    cv2.imwrite(str(tmp_path / "moving_now" / "7.png"), np.full((60, 80), 2, np.uint8))
    with pytest.raises(InputError, match="0, 1 or 255"):
        oracle.analyse(np.zeros((60, 80), np.uint8), 7)
    with pytest.raises(InputError, match="expected"):
        oracle.analyse(np.zeros((30, 80), np.uint8), T_NS)


def test_registered_by_name(tmp_path) -> None:
    _write(tmp_path)
    assert "motion-oracle" in CLASSIFIERS
    assert isinstance(make_classifier("motion-oracle", labels_dir=tmp_path / "labels"), MotionOracle)
    with pytest.raises(MdvioError, match="labels folder"):
        make_classifier("motion-oracle")


@pytest.fixture(scope="module")
def hard_cam0(tmp_path_factory):
    out = tmp_path_factory.mktemp("hard")
    generate_sequence(SynthConfig("hard", seed=1, duration_s=2.0, cityscapes_every=0), out, progress=False)
    return out


def test_on_a_hard_frame_parked_is_static_and_the_billboard_truck_moving(hard_cam0) -> None:
    cam = hard_cam0 / "mav0" / "cam0"
    oracle, labels_oracle = MotionOracle(cam / "labels"), LabelOracle(cam / "labels")
    t_ns = int(sorted((cam / "data").glob("*.png"))[0].stem)
    image = cv2.imread(str(cam / "data" / f"{t_ns}.png"), cv2.IMREAD_GRAYSCALE)
    labels = cv2.imread(str(cam / "labels" / f"{t_ns}.png"), cv2.IMREAD_UNCHANGED)
    moving = cv2.imread(str(cam / "moving_now" / f"{t_ns}.png"), cv2.IMREAD_UNCHANGED)
    inner = lambda mask: cv2.erode(mask.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0  # noqa: E731
    cases = {
        "billboard truck or column": (inner((labels == STATIC) & (moving == 1)), MOVING, STATIC),
        "parked or standing": (inner((labels == MOVING) & (moving == 0)), STATIC, MOVING),
        "driving or walking": (inner((labels == MOVING) & (moving == 1)), MOVING, MOVING),
        "street": (inner((labels == STATIC) & (moving == 0)), STATIC, STATIC),
        "sky and trees": (inner(labels == UNSTABLE), UNSTABLE, UNSTABLE),
    }
    motion, looks = oracle.analyse(image, t_ns), labels_oracle.analyse(image, t_ns)
    for name, (mask, motion_class, label_class) in cases.items():
        v, u = np.nonzero(mask)
        assert len(u) > 200, name
        uv = np.column_stack([u, v])[:: max(1, len(u) // 300)].astype(float)
        assert np.all(motion.class_probs_at(uv).argmax(axis=1) == motion_class), name
        assert np.all(looks.class_probs_at(uv).argmax(axis=1) == label_class), name


def test_a_frontend_classifies_with_it(hard_cam0) -> None:
    cam = hard_cam0 / "mav0" / "cam0"
    camera = read_euroc_camera_yaml(cam / "sensor.yaml").camera
    config = replaced(
        FrontendConfig(), classification={"classifier": "motion-oracle"}, verification={"descriptor": "orb"}
    )
    frontend = build_frontend(camera, config, labels_dir=cam / "labels")
    assert isinstance(frontend.classifier, MotionOracle)


def test_vio_run_with_the_motion_oracle(hard_cam0, tmp_path) -> None:
    argv = ["run", "--sequence", str(hard_cam0), "--out", str(tmp_path), "--classifier", "motion-oracle"]
    assert main([*argv, "--descriptor", "orb", "--quiet"]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["status"] == "ok" and report["poses_written"] > 0

"""The whole frontend: real EuRoC frames with random-init MD-Net, and the acceptance run on a synthetic
`dynamic` sequence with the label oracle (motion filter on vs off)."""

from __future__ import annotations

import glob
from pathlib import Path

import cv2
import numpy as np
import pytest

from mdvio.calib.camera import make_camera
from mdvio.calib.euroc_defaults import EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION
from mdvio.calib.euroc_yaml import read_euroc_camera_yaml
from mdvio.errors import InputError, MdvioError
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.frontend import build_frontend, make_classifier, summarize
from mdvio.frontend.undistort import OpenCvRadtan
from mdvio.tunables import replaced
from mdvio.vio.cli import main as vio_main
from tests.helpers import shared_path


def _euroc_frames(n: int) -> list[tuple[int, np.ndarray]]:
    folder = shared_path("euroc_v101_micro", "mav0", "cam0", "data")
    files = sorted(glob.glob(str(folder / "*.png")))[:n]
    return [(int(Path(f).stem), cv2.imread(f, cv2.IMREAD_GRAYSCALE)) for f in files]


def _euroc_camera():
    return make_camera("radtan", EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION)


@pytest.mark.parametrize("descriptor", ["mdnet", "freak"])
def test_random_init_mdnet_frontend_tracks_real_frames(descriptor):
    camera = _euroc_camera()
    config = replaced(
        FrontendConfig(),
        filter={"motion_filter": False},
        verification={"descriptor": descriptor},
        detection={"max_features": 150},
        classification={"classifier": "mdnet", "preset": "cpu"},
    )
    frontend = build_frontend(camera, config, random_init_seed=0)
    first_ids, stats = None, []
    for t_ns, image in _euroc_frames(12):
        obs, s = frontend.process(t_ns, image)
        stats.append(s)
        first_ids = obs.track_ids if first_ids is None else first_ids
    # the MAV stands still: tracks survive, keep their ids, and agree with the camera model's undistortion
    assert len(obs.track_ids) >= 0.9 * 150 and len(np.intersect1d(first_ids, obs.track_ids)) > 0.8 * len(first_ids)
    np.testing.assert_allclose(obs.xy, camera.undistort_points(frontend.tracks.uv.astype(np.float64)))
    np.testing.assert_allclose(obs.class_probs.sum(axis=1), 1.0, atol=1e-6)
    summary = summarize(stats)
    # classified on the first frame and then every 5th; RANSAC on every later frame
    assert summary["classified_frames"] == 3 and stats[0].classified and not stats[1].classified
    assert summary["ransac_inlier_ratio_mean"] > 0.95
    assert summary["times_ms"]["total"]["median"] > 0


def test_opencv_stand_in_undistortion_agrees_with_the_calib_camera(rng):
    camera = _euroc_camera()
    stand_in = OpenCvRadtan(camera.fx, camera.fy, camera.cx, camera.cy, camera.dist)
    uv = rng.uniform([20, 20], [730, 460], (100, 2))
    np.testing.assert_allclose(stand_in.undistort_points(uv), camera.undistort_points(uv), atol=1e-9)


def test_bad_inputs_raise_project_errors():
    camera = _euroc_camera()
    frontend = build_frontend(
        camera, replaced(FrontendConfig(), classification={"classifier": "none"}, verification={"descriptor": "none"})
    )
    with pytest.raises(InputError, match="uint8"):
        frontend.process(0, np.zeros((10, 10), np.float32))
    with pytest.raises(MdvioError, match="labels folder"):
        build_frontend(camera, replaced(FrontendConfig(), classification={"classifier": "oracle"}))
    with pytest.raises(MdvioError, match="unknown classifier"):
        make_classifier("segformer")
    with pytest.raises(MdvioError, match="'segformer' is not one of"):  # a config refuses the name when it is built
        replaced(FrontendConfig(), classification={"classifier": "segformer"})


@pytest.fixture(scope="module")
def dynamic_sequence(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("synth") / "dynamic"
    assert (
        vio_main(
            ["synth", "--preset", "dynamic", "--seed", "3", "--duration", "1.5", "--out", str(out), "--no-progress"]
        )
        == 0
    )
    return out / "mav0" / "cam0"


def _run_oracle(cam0: Path, motion_filter: bool) -> tuple[float, dict]:
    """Share of kept corners lying on moving/unstable pixels over all frames, and the run summary."""
    camera = read_euroc_camera_yaml(cam0 / "sensor.yaml").camera
    config = replaced(
        FrontendConfig(),
        filter={"motion_filter": motion_filter},
        verification={"descriptor": "orb"},
        classification={"classifier": "oracle"},
    )
    frontend = build_frontend(camera, config, labels_dir=cam0 / "labels")
    on_bad = kept = 0
    stats = []
    stamps = [int(line.split(",")[0]) for line in (cam0 / "data.csv").read_text().splitlines() if line[:1].isdigit()]
    for t_ns in stamps:
        _, s = frontend.process(t_ns, cv2.imread(str(cam0 / "data" / f"{t_ns}.png"), cv2.IMREAD_GRAYSCALE))
        stats.append(s)
        labels = cv2.imread(str(cam0 / "labels" / f"{t_ns}.png"), cv2.IMREAD_UNCHANGED)
        u, v = np.rint(frontend.tracks.uv).astype(int).T
        on_bad += int(np.isin(labels[v, u], (0, 1)).sum())
        kept += len(u)
    return on_bad / max(kept, 1), summarize(stats)


@pytest.mark.slow
def test_acceptance_motion_filter_keeps_static_corners_and_raises_the_inlier_ratio(dynamic_sequence):
    share_on, summary_on = _run_oracle(dynamic_sequence, motion_filter=True)
    share_off, summary_off = _run_oracle(dynamic_sequence, motion_filter=False)
    print(
        f"\nkept corners on moving/unstable pixels: filter on {100 * share_on:.1f} %, off {100 * share_off:.1f} %;"
        f" RANSAC inlier ratio on {100 * summary_on['ransac_inlier_ratio_mean']:.1f} %,"
        f" off {100 * summary_off['ransac_inlier_ratio_mean']:.1f} %; dropped {summary_on['filter_dropped']}"
    )
    assert share_on <= 0.05
    assert share_off > 2 * share_on  # the sequence really has dynamic content for the filter to remove
    assert summary_on["filter_dropped"]["moving"] > 0
    assert summary_on["ransac_inlier_ratio_mean"] > summary_off["ransac_inlier_ratio_mean"]

"""Rotation-only footage warped from the real EuRoC excerpt: the IMU agrees with the ground truth, the warp is the
exact view of a camera turning about the source camera's centre (the source's own little turn taken out, so the
images turn as the ground truth does), and the files are a mono EuRoC sequence."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mdvio.calib.euroc_yaml import read_euroc_camera_yaml
from mdvio.datasets.euroc.groundtruth import read_tum_groundtruth
from mdvio.datasets.euroc.reader import load_gray, open_euroc
from mdvio.datasets.euroc.writer import write_png
from mdvio.datasets.synthetic.warped_rotation import (
    ZOOM,
    RotationWarp,
    SourceRig,
    generate_warped_rotation,
    measure_source_rotations,
    pingpong,
    read_source,
    rotation_trajectory,
    source_views,
    virtual_camera,
)
from tests.helpers import shared_path

DURATION_S = 3.0
SEED = 1
STATIC_START_S = 1.0  # shorter than the default so that 3 s turn by a few degrees


@pytest.fixture(scope="module")
def source() -> Path:
    return shared_path("euroc_v101_micro")


@pytest.fixture(scope="module")
def rig(source: Path) -> SourceRig:
    return read_source(source)  # it tracks the source's frames to measure its turn: once for the module


@pytest.fixture(scope="module")
def footage(source: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("warped_rotation")
    return generate_warped_rotation(source, out, DURATION_S, SEED, static_start_s=STATIC_START_S, progress=False)


def test_footage_is_a_mono_euroc_sequence_with_the_source_extrinsics(source: Path, footage: Path) -> None:
    seq = open_euroc(footage)
    src = read_euroc_camera_yaml(source / "mav0" / "cam0" / "sensor.yaml")
    assert seq.cam1 is None and seq.groundtruth is not None and seq.groundtruth.source == "asl"
    assert len(seq.frames(0)) == int(DURATION_S * 20) + 1
    assert seq.frames(0)[0].t_ns == int((source / "mav0" / "cam0" / "data.csv").read_text().splitlines()[1][:19])
    np.testing.assert_allclose(seq.cam0.T_B_C, src.T_B_C, atol=1e-12)
    cam = seq.cam0.camera
    assert not np.any(cam.dist) and cam.resolution == src.camera.resolution
    np.testing.assert_allclose([cam.fx, cam.fy], [src.camera.fx * ZOOM, src.camera.fy * ZOOM])
    tum = read_tum_groundtruth(footage / "groundtruth.txt", Counter())
    np.testing.assert_array_equal(tum.t_ns, [f.t_ns for f in seq.frames(0)])


def test_imu_integrated_back_reproduces_the_groundtruth_rotation(footage: Path) -> None:
    seq = open_euroc(footage)
    gt = seq.groundtruth
    assert gt is not None
    np.testing.assert_array_equal(gt.t_ns, seq.imu.t_ns)
    turned = Rotation.from_matrix(gt.T_W_B[0, :3, :3]).inv() * Rotation.from_matrix(gt.T_W_B[-1, :3, :3])
    assert np.degrees(turned.magnitude()) > 1.0  # the sequence does turn (a few degrees, AMPLITUDE)
    rate = seq.imu.gyro - gt.bias_gyro
    dt = np.diff(seq.imu.t_ns) * 1e-9
    steps = Rotation.from_rotvec(0.5 * (rate[:-1] + rate[1:]) * dt[:, None])  # midpoint rule
    R = Rotation.from_matrix(gt.T_W_B[0, :3, :3])
    worst = 0.0
    for k, step in enumerate(steps, start=1):
        R = R * step
        worst = max(worst, (R.inv() * Rotation.from_matrix(gt.T_W_B[k, :3, :3])).magnitude())
    assert np.degrees(worst) < 0.05


def test_the_warp_is_exact_for_pure_rotation_at_any_depth(rig: SourceRig, footage: Path) -> None:
    seq = open_euroc(footage)
    k = len(seq.frames(0)) - 1  # the most turned frame
    T_W_V = read_tum_groundtruth(footage / "groundtruth.txt", Counter()).T_W_B[k] @ seq.cam0.T_B_C
    virtual = seq.cam0.camera
    # points at very different depths, in directions spread over the virtual view
    uv_grid = np.array([[40, 30], [700, 60], [376, 240], [90, 450], [650, 420]], dtype=float)
    rays = np.column_stack([uv_grid, np.ones(len(uv_grid))]) @ np.linalg.inv(virtual.K).T
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    depths = np.array([0.5, 5.0, 500.0])
    p_V = (rays[None, :, :] * depths[:, None, None]).reshape(-1, 3)
    p_W = p_V @ T_W_V[:3, :3].T + T_W_V[:3, 3]
    # through the virtual camera from the written pose, and through the source camera of the frame shown, at its
    # centre and with its own turn from the first frame
    j = pingpong(k, len(rig.image_paths))
    R_W_Sj = rig.R_W_S @ rig.R_Sj_S0[j].T
    uv_virtual = virtual.project((p_W - T_W_V[:3, 3]) @ T_W_V[:3, :3])
    uv_source = rig.camera.project((p_W - rig.c_W) @ R_W_Sj)
    np.testing.assert_allclose(uv_virtual, np.tile(uv_grid, (3, 1)), atol=1e-9)
    assert rig.camera.in_image(uv_source).all()
    traj = rotation_trajectory(rig, "rotation", DURATION_S, SEED, STATIC_START_S)
    t_s = np.array([(f.t_ns - rig.t0_ns) * 1e-9 for f in seq.frames(0)])
    shown, R_Sj_V = source_views(rig, traj, t_s)
    R_S_V = R_Sj_V[k]
    assert shown[k] == j and np.degrees(Rotation.from_matrix(R_S_V).magnitude()) > 1.0
    warp = RotationWarp(virtual_camera(rig.camera), rig.camera)
    map_x, map_y = warp.maps(R_S_V)
    u, v = uv_grid[:, 0].astype(int), uv_grid[:, 1].astype(int)
    mapped = np.tile(np.column_stack([map_x[v, u], map_y[v, u]]), (3, 1))
    assert np.abs(mapped - uv_source).max() < 0.05
    assert np.abs(warp.to_source(uv_virtual, R_S_V) - uv_source).max() < 1e-6
    # and the written image is the source frame sampled through these maps
    image = load_gray(rig.image_paths[j])
    expected = cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    np.testing.assert_array_equal(seq.frames(0)[k].load(), expected)


def test_the_footage_turns_as_its_groundtruth_says(footage: Path) -> None:
    # what a camera sees of the footage: its frames' rotation from the first, measured from the images alone
    seq = open_euroc(footage)
    frames = seq.frames(0)
    measured = measure_source_rotations([str(f.path) for f in frames], seq.cam0.camera)
    R_W_C = read_tum_groundtruth(footage / "groundtruth.txt", Counter()).T_W_B[:, :3, :3] @ seq.cam0.T_B_C[:3, :3]
    truth = np.einsum("nji,jk->nik", R_W_C, R_W_C[0])  # first-frame directions in frame k's camera
    errors = (Rotation.from_matrix(measured).inv() * Rotation.from_matrix(truth)).magnitude()
    # the source turns ~0.1 deg over these frames by itself: left in the images, the errors would be as large
    assert np.degrees(errors.max()) < 0.03, np.degrees(errors.max())


def test_the_source_turn_is_measured_from_its_images(rig: SourceRig, tmp_path: Path) -> None:
    camera = rig.camera
    first = load_gray(rig.image_paths[0])
    R_1_0 = Rotation.from_rotvec(np.radians([0.15, -0.25, 0.1])).as_matrix()
    # the first frame as a camera turned by R_1_0 about its centre sees it: each pixel's ray back into frame 0
    u, v = np.meshgrid(np.arange(camera.width, dtype=float), np.arange(camera.height, dtype=float))
    rays_1 = camera.unproject(np.column_stack([u.ravel(), v.ravel()]))
    uv_0 = camera.project(rays_1 @ R_1_0).astype(np.float32).reshape(camera.height, camera.width, 2)
    turned = cv2.remap(first, uv_0[..., 0], uv_0[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    paths = [tmp_path / "0.png", tmp_path / "1.png"]
    write_png(paths[0], first)
    write_png(paths[1], turned)
    measured = measure_source_rotations([str(p) for p in paths], camera)
    np.testing.assert_allclose(measured[0], np.eye(3))
    error = Rotation.from_matrix(measured[1].T @ R_1_0).magnitude()
    assert np.degrees(error) < 0.005, np.degrees(error)


def test_rays_the_source_does_not_see_are_outside(rig: SourceRig) -> None:
    warp = RotationWarp(virtual_camera(rig.camera), rig.camera)
    map_x, map_y = warp.maps(Rotation.from_euler("y", 180, degrees=True).as_matrix())
    assert (map_x == -1).all() and (map_y == -1).all()
    map_x, _ = warp.maps(np.eye(3))
    assert (map_x >= 0).all()  # the zoomed view fits in the source image when it does not turn


def test_pingpong_plays_the_frames_forwards_and_backwards() -> None:
    assert [pingpong(k, 4) for k in range(10)] == [0, 1, 2, 3, 2, 1, 0, 1, 2, 3]


@pytest.mark.slow
def test_vio_runs_it_without_a_traceback(footage: Path, tmp_path: Path) -> None:
    argv = [sys.executable, "-m", "mdvio.vio.cli", "run", "--sequence", str(footage), "--out", str(tmp_path / "run")]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=240)
    assert done.returncode in (0, 3), done.stderr[-2000:]
    assert "Traceback" not in done.stderr
    assert json.loads((tmp_path / "run" / "report.json").read_text())["status"]

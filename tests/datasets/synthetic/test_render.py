"""The renderer: projection of known 3-D points with the written calibration, z-buffer, labels, speed."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from mdvio.calib.euroc_defaults import EUROC_T_B_C0
from mdvio.calib.euroc_yaml import read_euroc_camera_yaml
from mdvio.classes import MOVING, STATIC, UNSTABLE
from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.synthetic import textures
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.scene import SyntheticScene
from mdvio.datasets.synthetic.sequence import SynthConfig, euroc_camera, generate_sequence
from mdvio.datasets.synthetic.world import BUILDING, Quad, make_world

BOARD_SQUARES = (8, 6)
SQUARE_M = 0.12


def _board_in_front(T_W_C: np.ndarray, distance_m: float) -> tuple[Quad, np.ndarray]:
    """A checkerboard quad facing the camera `distance_m` ahead, and its inner corners `(35, 3)` in the world."""
    tex = textures.checkerboard(BOARD_SQUARES, 32)
    cols, rows = BOARD_SQUARES
    w, h = (cols + 2) * SQUARE_M, (rows + 2) * SQUARE_M  # one white square of border each side
    # Board corners in the camera frame (x right, y down), slightly tilted so it is a general plane.
    R_tilt = cv2.Rodrigues(np.array([0.15, -0.25, 0.05]))[0]
    corners_C = np.array([[-w / 2, -h / 2, 0], [w / 2, -h / 2, 0], [w / 2, h / 2, 0], [-w / 2, h / 2, 0]]) @ R_tilt.T
    corners_C += [0.1, 0.05, distance_m]
    inner = np.array(
        [[-w / 2 + (i + 1) * SQUARE_M, -h / 2 + (j + 1) * SQUARE_M, 0] for j in range(1, rows) for i in range(1, cols)]
    )
    inner_C = inner @ R_tilt.T + [0.1, 0.05, distance_m]
    to_W = lambda p: p @ T_W_C[:3, :3].T + T_W_C[:3, 3]  # noqa: E731
    return Quad(to_W(corners_C), tex, BUILDING), to_W(inner_C)


@pytest.mark.parametrize("distortion", ["radtan", "none"])
def test_known_points_project_onto_the_rendered_pixels(tmp_path, distortion: str) -> None:
    config = SynthConfig(preset="static", seed=4, duration_s=0.1, motion="handheld", distortion=distortion)
    traj = make_trajectory(config.motion, 0.1, config.seed)
    world = make_world("static", config.seed)
    board, inner_W = _board_in_front(traj.T_W_B(0.0) @ EUROC_T_B_C0, 1.6)
    world.add_quad(board)
    generate_sequence(config, tmp_path, world=world, progress=False)
    # Everything from disk: calibration from sensor.yaml, poses from the ground-truth csv, the PNG.
    sensor = read_euroc_camera_yaml(tmp_path / "mav0" / "cam0" / "sensor.yaml")
    seq = open_euroc(tmp_path)
    checked = 0
    for frame in seq.frames():
        gt = np.flatnonzero(seq.groundtruth.t_ns == frame.t_ns)[0]
        T_C_W = np.linalg.inv(seq.groundtruth.T_W_B[gt] @ sensor.T_B_C)
        expected = sensor.camera.project(inner_W @ T_C_W[:3, :3].T + T_C_W[:3, 3])
        image = frame.load()
        found, detected = cv2.findChessboardCorners(image, (BOARD_SQUARES[0] - 1, BOARD_SQUARES[1] - 1))
        assert found, f"board not detected at {frame.t_ns}"
        detected = cv2.cornerSubPix(
            image, detected, (5, 5), (-1, -1), (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
        ).reshape(-1, 2)
        if np.linalg.norm(detected[0] - expected[0]) > np.linalg.norm(detected[0] - expected[-1]):
            detected = detected[::-1]  # OpenCV may order the corners from the other end
        err = np.linalg.norm(detected - expected, axis=1)
        assert err.max() < 0.5, err.max()
        checked += 1
    assert checked == 3


def test_zbuffer_keeps_static_points_visible_or_hidden_never_behind() -> None:
    world = make_world("static", 2)
    camera = euroc_camera("radtan")
    scene = SyntheticScene(world, camera, EUROC_T_B_C0, make_trajectory("car", 5.0, 2))
    frame = scene.render(2.0)
    p_W = world.sample_static_points(20000, seed=1)
    T_C_W = np.linalg.inv(frame.T_W_C)
    p_C = p_W @ T_C_W[:3, :3].T + T_C_W[:3, 3]
    ahead = p_C[:, 2] > 0.5
    uv = camera.project(p_C[ahead])
    inside = camera.in_image(uv, border_px=1.0)
    uv, z = uv[inside], p_C[ahead][inside, 2]
    rendered = frame.depth[np.round(uv[:, 1]).astype(int), np.round(uv[:, 0]).astype(int)]
    visible = np.abs(rendered - z) < 0.02 * z
    behind = rendered > z * 1.05 + 0.05  # the renderer drew something farther than a surface point in front
    assert len(z) > 2000 and visible.mean() > 0.4
    assert behind.mean() < 0.01, behind.mean()
    # The back-projection API returns the points themselves for the visible ones.
    np.testing.assert_allclose(
        scene.points_W(frame, uv[visible][:200])[:, 2], p_W[ahead][inside][visible][:200, 2], atol=0.05
    )


def test_dynamic_preset_has_big_movers_and_every_class() -> None:
    world = make_world("dynamic", 0)
    camera = euroc_camera("none")
    scene = SyntheticScene(world, camera, EUROC_T_B_C0, make_trajectory("handheld", 20.0, 0), distort=False)
    shares, seen = [], set()
    for t in np.arange(0.0, 20.0, 0.5):
        labels = scene.render(float(t)).motion_labels
        shares.append(np.mean(labels == MOVING))
        seen |= set(np.unique(labels).tolist())
    shares = np.array(shares)
    assert np.any((shares >= 0.3) & (shares <= 0.6)), shares
    assert {UNSTABLE, MOVING, STATIC} <= seen


def test_quiet_preset_is_the_loop_street_with_movers_a_few_percent_of_the_pixels() -> None:
    quiet, loop = make_world("quiet", 4), make_world("loop", 4)
    assert len(quiet.static_quads) == len(loop.static_quads)
    assert all(np.array_equal(a.corners, b.corners) for a, b in zip(quiet.static_quads, loop.static_quads, strict=True))
    assert 0 < len(quiet.movers) <= len(loop.movers) / 4
    scene = SyntheticScene(quiet, euroc_camera("none"), EUROC_T_B_C0, make_trajectory("car", 20.0, 4), distort=False)
    labels = np.stack([scene.render(float(t)).motion_labels for t in np.arange(1.0, 20.0, 2.0)])
    # the paper's smallest class (Table II) is 2.7 % of the pixels; the loop street's movers are ~20 %
    assert 0.005 < np.mean(labels == MOVING) < 0.12, np.mean(labels == MOVING)
    assert {UNSTABLE, MOVING, STATIC} <= set(np.unique(labels).tolist())


def test_canyon_preset_has_the_paper_proportions_sky_rare_and_movers_common() -> None:
    canyon = make_world("canyon", 2)
    assert not any(q.variants for q in canyon.static_quads)  # no trees: the sky is the only unstable surface
    assert len(canyon.movers) > len(make_world("loop", 2).movers)  # dynamic's queue and crowds
    scene = SyntheticScene(canyon, euroc_camera("none"), EUROC_T_B_C0, make_trajectory("handheld", 20.0, 2))
    labels = np.stack([scene.render(float(t)).motion_labels for t in np.arange(1.0, 20.0, 2.0)])
    # Table II: unstable 2.7 %, moving 35.8 %; the dynamic street's sky and trees are ~16 %
    assert 0.003 < np.mean(labels == UNSTABLE) < 0.08, np.mean(labels == UNSTABLE)
    assert 0.15 < np.mean(labels == MOVING) < 0.5, np.mean(labels == MOVING)


def test_unstable_textures_change_and_static_ones_do_not() -> None:
    world = make_world("dynamic", 3)
    camera = euroc_camera("none")
    scene = SyntheticScene(world, camera, EUROC_T_B_C0, make_trajectory("car", 10.0, 3), distort=False)
    T_W_C = scene.T_W_C(0.0)
    a, b = scene.render(4.0, T_W_C), scene.render(4.05, T_W_C)
    same_label = a.label_ids == b.label_ids
    static = same_label & (a.motion_labels == STATIC)
    unstable = same_label & (a.motion_labels == UNSTABLE)
    assert static.sum() > 10000 and unstable.sum() > 1000
    diff = np.abs(a.gray.astype(int) - b.gray.astype(int))
    assert np.mean(diff[static] == 0) > 0.99
    assert np.mean(diff[unstable] > 3) > 0.3


def test_render_speed_is_enough_for_tests() -> None:
    """Lenient: the bench script (bench/bench_synth.py) measures it properly; the issue asks >= 10 frames/s."""
    world = make_world("dynamic", 1)
    scene = SyntheticScene(world, euroc_camera("radtan"), EUROC_T_B_C0, make_trajectory("handheld", 5.0, 1))
    scene.render(0.0)
    seconds = []
    for t in np.arange(0.05, 0.55, 0.05):
        start = time.perf_counter()
        scene.render(float(t))
        seconds.append(time.perf_counter() - start)
    # the fastest of ten frames: whatever else shares the two cores (a full suite) slows some frames, not the
    # renderer, and would drag a mean under the bound
    fps = 1.0 / min(seconds)
    assert fps > 3.0, fps

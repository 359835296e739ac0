"""The truth of motion beside the class labels (`moving_now`), the movers' spin, and the `hard` preset.

Checked against the scene's own geometry (mover poses and speeds, the rendered labels and depth), not against
recorded outputs; the other presets' worlds are pinned by a few of their seeded numbers.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mdvio.calib.euroc_defaults import EUROC_T_B_C0
from mdvio.classes import MOVING, STATIC, UNSTABLE, VOID
from mdvio.datasets.synthetic.scene import SyntheticScene
from mdvio.datasets.synthetic.sequence import SynthConfig, euroc_camera, generate_sequence
from mdvio.datasets.synthetic.world import (
    BUILDING,
    BUS,
    CAR,
    HARD_COLUMN_SPIN,
    HARD_COLUMNS,
    HARD_ONCOMING_SPEED_MPS,
    MOVING_NOW_MPS,
    PERSON,
    Mover,
    World,
    make_world,
    ring_point,
)

SEED = 1
TIMES_S = np.arange(0.0, 20.0, 0.5)


@pytest.fixture(scope="module")
def hard() -> World:
    return make_world("hard", SEED)


def _group(world: World, name: str) -> list[Mover]:
    return [m for m in world.movers if m.group == name]


def _labels(mover: Mover) -> set[int]:
    return {q.label_id for q in mover.quads}


def _billboard_trucks(world: World) -> list[Mover]:
    """The queue's billboard trucks and the oncoming ones: driving movers whose quads are all building."""
    return [m for m in world.movers if _labels(m) == {BUILDING} and m.group != "column"]


def _look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """`T_W_C` of a level camera (x right, y down, z ahead) at `eye` looking at `target`."""
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, eye
    return T


def _visible_pixels(scene: SyntheticScene, mover: Mover, t_s: float) -> tuple[np.ndarray, object]:
    """Render the mover from the road's centre line a few metres back and return the `(N, 2)` integer pixels where
    inner points of its quads are seen (in the image, not hidden by anything nearer), and the frame."""
    T_W_O = mover.pose(t_s, np.zeros(3))
    eye = ring_point(mover.theta(t_s) - 0.12, 0.0)[0] + [0.0, 0.0, 1.5]
    centre_W = T_W_O[:3, :3] @ np.concatenate([q.corners for q in mover.quads]).mean(axis=0) + T_W_O[:3, 3]
    frame = scene.render(t_s, _look_at(eye, centre_W))
    T_C_W = np.linalg.inv(frame.T_W_C)
    grid = np.linspace(0.25, 0.75, 5)
    a, b = (g.ravel() for g in np.meshgrid(grid, grid))
    pixels = []
    for q in mover.quads:
        c = q.corners @ T_W_O[:3, :3].T + T_W_O[:3, 3]
        top = c[0] + a[:, None] * (c[1] - c[0])
        bottom = c[3] + a[:, None] * (c[2] - c[3])
        p_W = top + b[:, None] * (bottom - top)
        p_C = p_W @ T_C_W[:3, :3].T + T_C_W[:3, 3]
        ahead = p_C[:, 2] > 0.5
        if not ahead.any():
            continue
        uv = scene.camera.project(p_C[ahead])
        inside = scene.camera.in_image(uv, border_px=2.0)
        px = np.round(uv[inside]).astype(int)
        seen = np.abs(frame.depth[px[:, 1], px[:, 0]] - p_C[ahead][inside, 2]) < 0.03 * p_C[ahead][inside, 2]
        pixels.append(px[seen])
    return (np.concatenate(pixels) if pixels else np.zeros((0, 2), int)), frame


def _check_seen(scene: SyntheticScene, movers: list[Mover], times: list[float], moving: int, cls: int) -> int:
    """For each (mover, time), where the mover is seen: `moving_now` is `moving` and the class label is `cls`
    (on all but a few pixels: people walk through columns and parked cars, at about the same depth). Returns how
    many were seen."""
    checked = 0
    for mover, t_s in zip(movers, times, strict=True):
        px, frame = _visible_pixels(scene, mover, t_s)
        if len(px) < 10:
            continue
        right = (frame.moving_now[px[:, 1], px[:, 0]] == moving) & (frame.motion_labels[px[:, 1], px[:, 0]] == cls)
        assert right.mean() > 0.8, (mover.group, right.mean())
        checked += 1
    return checked


def test_spin_turns_a_mover_about_its_own_vertical_and_defaults_to_nothing(hard: World) -> None:
    quads = hard.movers[-1].quads
    still = Mover(quads, 1.0, 0.02, 3.0)
    spun = Mover(quads, 1.0, 0.02, 3.0, spin_rate=0.8, spin_phase=0.3)
    for t in (0.0, 1.7):
        a, b = still.pose(t, np.zeros(3)), spun.pose(t, np.zeros(3))
        np.testing.assert_array_equal(a[:3, 3], b[:3, 3])
        angle = 0.3 + 0.8 * t
        Rz = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
        np.testing.assert_allclose(b[:3, :3], Rz @ a[:3, :3], atol=1e-12)
    assert Mover(quads, 1.0).spin_rate == 0.0 and Mover(quads, 1.0).spin_phase == 0.0


def test_moves_at_counts_speed_and_spin_but_not_a_billboard_turning(hard: World) -> None:
    quads = hard.movers[-1].quads
    assert not Mover(quads, 1.0).moves_at(3.0)  # parked
    assert not Mover(quads, 1.0, billboard=True).moves_at(3.0)  # a person standing still, turning to the camera
    assert Mover(quads, 1.0, spin_rate=0.5).moves_at(3.0)  # turning in place
    assert Mover(quads, 1.0, 1.0 / 25).moves_at(3.0)  # about 1 m/s
    # crossing the road back and forth: still for an instant at each end of its sway
    crossing = Mover(quads, 1.0, sway_m=5.0, sway_omega=0.2, sway_phase=0.0)
    t_turn = 0.5 * np.pi / 0.2
    assert crossing.speed(t_turn) < MOVING_NOW_MPS and not crossing.moves_at(t_turn)
    assert crossing.moves_at(t_turn + 1.5)


def test_other_presets_keep_their_seeded_movers() -> None:
    """Pinned numbers of the dynamic street (drawn before this preset existed): the draws did not move."""
    movers = make_world("dynamic", SEED).movers
    assert len(movers) == 407
    expected = [
        (0.9844177635962933, -0.248255006750492, 2.1),
        (3.95718796018784, 0.0, 3.0),
        (6.114852937016029, 0.039270332242619235, 3.324814186821452),
    ]
    for mover, (theta0, rate, offset) in zip((movers[0], movers[7], movers[-1]), expected, strict=True):
        assert (mover.theta0, mover.theta_rate, mover.offset_m) == pytest.approx((theta0, rate, offset), rel=1e-12)
        assert mover.spin_rate == 0.0
    for world in (make_world("loop", SEED), make_world("dynamic", SEED)):
        assert all(m.spin_rate == 0.0 and not m.group.startswith(("parked", "standing", "col")) for m in world.movers)
        assert not any(_labels(m) & {BUILDING} for m in world.movers)  # nothing static-looking moves there


def test_hard_preset_contents(hard: World) -> None:
    parked, standing, columns = _group(hard, "parked"), _group(hard, "standing"), _group(hard, "column")
    trucks = _billboard_trucks(hard)
    assert len(parked) >= 20 and {np.sign(m.offset_m) for m in parked} == {-1.0, 1.0}
    assert len(standing) >= 20 and len(columns) == HARD_COLUMNS and len(trucks) >= 3
    assert all(_labels(m) <= {CAR, BUS} for m in parked) and all(_labels(m) == {PERSON} for m in standing)
    assert all(_labels(m) == {BUILDING} for m in columns)
    for m in parked + standing:
        assert not any(m.moves_at(float(t)) for t in TIMES_S)
    for m in columns:
        assert HARD_COLUMN_SPIN[0] <= abs(m.spin_rate) <= HARD_COLUMN_SPIN[1]
        assert m.speed(3.0) == 0.0 and all(m.moves_at(float(t)) for t in TIMES_S)
    oncoming = [m for m in trucks if m.group == "billboard-truck"]
    queue = [m for m in trucks if m.group == "jam"]
    assert oncoming and queue
    for m in oncoming:  # a constant ring rate: the speed varies a little round the ellipse
        speeds = np.array([m.speed(float(t)) for t in TIMES_S])
        assert HARD_ONCOMING_SPEED_MPS[0] - 1.0 < speeds.mean() < HARD_ONCOMING_SPEED_MPS[1] + 1.0
        assert speeds.min() > 3.0
    speeds = np.array([[m.speed(float(t)) for t in np.arange(0.0, 60.0, 0.25)] for m in queue])
    assert speeds.max() < 4.0 and 0.8 < speeds.mean() < 2.0  # slow, the camera's way
    assert speeds.min() < MOVING_NOW_MPS  # the queue really stops now and then


def test_moving_now_on_what_moves_and_what_does_not(hard: World) -> None:
    scene = SyntheticScene(hard, euroc_camera("radtan"), EUROC_T_B_C0)
    trucks = _billboard_trucks(hard)
    truck_times = [next(float(t) for t in TIMES_S if m.speed(float(t)) > 0.5) for m in trucks]
    columns = _group(hard, "column")
    parked = _group(hard, "parked")[::4]
    standing = _group(hard, "standing")[::3]
    driving = [m for m in hard.movers if m.group == "" and abs(m.theta_rate) > 0.1]  # the free traffic
    assert _check_seen(scene, trucks, truck_times, 1, STATIC) >= 2  # looks and is labelled static, moves
    assert _check_seen(scene, columns, [2.0] * len(columns), 1, STATIC) >= 3
    assert _check_seen(scene, parked, [2.0] * len(parked), 0, MOVING) >= 3  # labelled moving, never moves
    assert _check_seen(scene, standing, [2.0] * len(standing), 0, MOVING) >= 3
    assert _check_seen(scene, driving, [2.0] * len(driving), 1, MOVING) >= 2


def test_moving_now_is_drawn_in_the_label_pass_and_changes_nothing_else(hard: World) -> None:
    """Every quad flagged moving gives the same image, labels and depth, and `moving_now` 1 wherever the class
    label is not void."""

    class AllMoving(World):
        def moving_now(self, t_s: float) -> np.ndarray:
            return np.ones(len(self.quads_at(t_s, np.zeros(3))), bool)

    everything = AllMoving(hard.static_quads, hard.movers, hard.cloudy_sky, hard.seed)
    T_W_C = _look_at(np.array([*ring_point(0.3, 0.0)[0][:2], 1.5]), np.array([*ring_point(0.5, 0.0)[0][:2], 1.5]))
    a = SyntheticScene(hard, euroc_camera("radtan"), EUROC_T_B_C0).render(1.0, T_W_C)
    b = SyntheticScene(everything, euroc_camera("radtan"), EUROC_T_B_C0).render(1.0, T_W_C)
    for name in ("gray", "label_ids", "motion_labels", "depth"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    sky = a.label_ids == 23
    assert np.all(b.moving_now[~sky] == 1) and np.all(b.moving_now[sky] == 0)  # the sky is no quad
    assert np.all(a.moving_now[a.motion_labels == UNSTABLE] == 0) and np.any(a.moving_now == 1)


def _read(path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert image is not None, path
    return image


def test_synth_writes_moving_now_for_every_frame(tmp_path) -> None:
    config = SynthConfig("hard", seed=SEED, duration_s=1.0, cityscapes_every=0)
    out = generate_sequence(config, tmp_path, progress=False)
    cam = out / "mav0" / "cam0"
    stems = sorted(p.name for p in (cam / "data").glob("*.png"))
    assert len(stems) == 21 and sorted(p.name for p in (cam / "moving_now").glob("*.png")) == stems
    seen_static_moving = seen_moving_still = 0
    for name in stems:
        image, labels, moving = (_read(cam / sub / name) for sub in ("data", "labels", "moving_now"))
        assert moving.dtype == np.uint8 and moving.shape == image.shape == labels.shape
        assert set(np.unique(moving)) <= {0, 1, VOID}
        np.testing.assert_array_equal(moving == VOID, labels == VOID)
        assert not np.any(moving[labels == UNSTABLE] == 1)  # foliage and sky flicker, they do not move
        seen_static_moving += int(np.sum((labels == STATIC) & (moving == 1)))
        seen_moving_still += int(np.sum((labels == MOVING) & (moving == 0)))
    assert seen_static_moving > 1000 and seen_moving_still > 1000  # appearance wrong both ways


def test_existing_presets_moving_now_agrees_with_their_class_labels(tmp_path) -> None:
    """Where nothing static-looking moves, moving_now is 1 only on moving-class pixels, and on most of them."""
    config = SynthConfig("dynamic", seed=SEED, duration_s=0.2, cityscapes_every=0)
    out = generate_sequence(config, tmp_path, progress=False)
    cam = out / "mav0" / "cam0"
    moving_px = moving_now_px = 0
    for path in sorted((cam / "labels").glob("*.png")):
        labels, moving = _read(path), _read(cam / "moving_now" / path.name)
        assert not np.any(moving[labels != MOVING] == 1)
        moving_px += int(np.sum(labels == MOVING))
        moving_now_px += int(np.sum(moving == 1))
    assert moving_px > 0 and moving_now_px > 0.5 * moving_px

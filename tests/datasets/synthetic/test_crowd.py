"""The dynamic preset's slow, coherent movers: a stop-and-go queue and crowds walking the camera's way.

Everything is checked against the scene's own geometry (mover poses, camera poses, the rendered labels and depth),
not against recorded outputs.
"""

from __future__ import annotations

import numpy as np
import pytest

from mdvio.calib.euroc_defaults import EUROC_T_B_C0
from mdvio.classes import MOVING
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.scene import SyntheticScene
from mdvio.datasets.synthetic.sequence import euroc_camera
from mdvio.datasets.synthetic.world import PERSON, Mover, make_world

SEED = 5
WALKING_MPS = (0.4, 2.2)  # what counts as walking pace in the checks
NEAR_M = 12.0  # walkers this close to the camera count as walking with it


def _position(mover: Mover, t_s: float) -> np.ndarray:
    """The mover's footprint centre in the world at `t_s`."""
    return mover.pose(t_s, np.zeros(3))[:3, 3]


def _group(world, name: str) -> list[Mover]:
    return [m for m in world.movers if m.group == name]


def test_only_the_dynamic_preset_has_the_queue_and_the_crowds() -> None:
    dynamic = make_world("dynamic", SEED)
    assert len(_group(dynamic, "jam")) >= 8 and len(_group(dynamic, "crowd")) >= 100
    for preset in ("static", "loop", "quiet"):
        assert not [m for m in make_world(preset, SEED).movers if m.group]


@pytest.mark.parametrize("seed", [1, 2, SEED])
def test_the_queue_moves_the_cameras_way_without_reversing_or_touching(seed: int) -> None:
    jam = _group(make_world("dynamic", seed), "jam")
    ts = np.arange(0.0, 60.0, 0.1)
    thetas = np.array([[m.theta(t) for m in jam] for t in ts])  # (T, N)
    assert np.all(np.diff(thetas, axis=0) >= 0.0)  # stop-and-go, never backwards
    speed = np.linalg.norm(np.diff([_position(jam[0], t) for t in ts], axis=0), axis=1) / np.diff(ts)
    assert speed.max() < 5.0 and speed.min() < 0.5 * speed.mean()  # crawling, with stops
    half_lengths = [np.ptp(np.concatenate([q.corners[:, 0] for q in m.quads])) / 2 for m in jam]
    for k, (ahead, behind) in enumerate(zip(jam[1:] + jam[:1], jam, strict=True)):
        gap = [np.linalg.norm(_position(ahead, t) - _position(behind, t)) for t in ts[::10]]
        assert min(gap) > half_lengths[k] + half_lengths[(k + 1) % len(jam)], k


def _footprint(mover: Mover) -> np.ndarray:
    """Half-extents `(2,)` of the mover's quads along its own x and y."""
    corners = np.concatenate([q.corners for q in mover.quads])
    return 0.5 * np.ptp(corners[:, :2], axis=0)


@pytest.mark.parametrize("seed", [1, SEED])
def test_the_camera_never_walks_through_the_crowd_or_the_queue(seed: int) -> None:
    world = make_world("dynamic", seed)
    traj = make_trajectory("handheld", 60.0, seed)
    coarse, fine = np.arange(0.0, 60.0, 1.0), np.arange(0.0, 60.0, 0.2)
    camera_coarse, camera_fine = traj.sample(coarse).p_W, traj.sample(fine).p_W
    for mover in _group(world, "crowd") + _group(world, "jam"):
        # Closing speeds stay under 5 m/s: a mover 10 m away at every whole second never comes near.
        near = [
            np.linalg.norm(_position(mover, t)[:2] - c[:2]) < 10.0 for t, c in zip(coarse, camera_coarse, strict=True)
        ]
        if not any(near):
            continue
        half = np.maximum(_footprint(mover), 0.3)  # a billboard's footprint: a person's half width around
        for t, c_W in zip(fine, camera_fine, strict=True):
            T_O_W = np.linalg.inv(mover.pose(float(t), c_W))
            c_O = T_O_W[:2, :3] @ c_W + T_O_W[:2, 3]
            assert np.any(np.abs(c_O) > half + 0.1), (mover.group, t)


def _visible_walkers(scene: SyntheticScene, crowd: list[Mover], t_s: float) -> set[int]:
    """Indices of the crowd's walkers near the camera (within `NEAR_M`, where the street still runs the camera's
    way) whose billboard centre is in the image at `t_s`, labelled person, at the walker's own depth (so not
    hidden by something nearer)."""
    frame = scene.render(t_s)
    T_C_W = np.linalg.inv(frame.T_W_C)
    seen = set()
    for k, mover in enumerate(crowd):
        T_W_O = mover.pose(t_s, frame.T_W_C[:3, 3])
        centre_W = T_W_O[:3, :3] @ mover.quads[0].corners.mean(axis=0) + T_W_O[:3, 3]
        p_C = T_C_W[:3, :3] @ centre_W + T_C_W[:3, 3]
        if p_C[2] < 0.5 or np.linalg.norm(p_C) > NEAR_M:
            continue
        uv = scene.camera.project(p_C[None])[0]
        if not scene.camera.in_image(uv[None], border_px=2.0)[0]:
            continue
        u, v = int(round(uv[0])), int(round(uv[1]))
        if frame.label_ids[v, u] == PERSON and abs(frame.depth[v, u] - p_C[2]) < 0.1 * p_C[2]:
            seen.add(k)
    return seen


def test_walkers_stay_in_view_for_seconds_walking_the_cameras_way() -> None:
    world = make_world("dynamic", SEED)
    traj = make_trajectory("handheld", 10.0, SEED)
    scene = SyntheticScene(world, euroc_camera("radtan"), EUROC_T_B_C0, traj)
    crowd = _group(world, "crowd")
    ts = np.arange(0.0, 6.01, 0.5)
    seen = [_visible_walkers(scene, crowd, float(t)) for t in ts]
    followed = 0
    for i, t in enumerate(ts[:-2]):
        for k in seen[i] & seen[i + 1] & seen[i + 2]:  # in view at t, t + 0.5 s and t + 1 s
            step = _position(crowd[k], t + 1.0) - _position(crowd[k], t)
            camera_step = np.diff(traj.sample(np.array([t, t + 1.0])).p_W, axis=0)[0]
            heading = camera_step / np.linalg.norm(camera_step)  # where the camera walked over the same second
            assert WALKING_MPS[0] < np.linalg.norm(step) < WALKING_MPS[1]
            assert step @ heading > 0.5 * np.linalg.norm(step)  # the camera's way, drifting a little sideways
            followed += 1
    assert followed >= 10, followed


def test_moving_share_reaches_a_third_of_the_image_but_not_all_of_it() -> None:
    scene = SyntheticScene(
        make_world("dynamic", SEED), euroc_camera("none"), EUROC_T_B_C0, make_trajectory("handheld", 10.0, SEED)
    )
    shares = np.array([np.mean(scene.render(float(t)).motion_labels == MOVING) for t in np.arange(0.0, 10.0, 1.0)])
    assert shares.max() >= 0.3 and np.median(shares) <= 0.6, shares

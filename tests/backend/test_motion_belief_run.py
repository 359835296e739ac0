"""The motion belief inside the estimator: simulated tracks of static points (some looking movable, like parked
cars) and of walkers (some looking static, like a billboard truck), through GTSAM's smoother."""

from __future__ import annotations

import numpy as np
import pytest

from mdvio.backend.estimator import NOMINAL_FOCAL_PX, VioEstimator
from mdvio.calib.euroc_defaults import EUROC_IMU_NOISE, EUROC_T_B_C0
from mdvio.datasets.synthetic.imu_sim import simulate_imu
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.tracks import TrackSimConfig, frame_times_ns, simulate_tracks
from mdvio.datasets.synthetic.world import make_world
from mdvio.eval.evaluate import evaluate
from mdvio.eval.trajectory import Trajectory
from mdvio.types import FrameObservations
from mdvio.vio.studies.backend_scenario import SYNTHETIC_CONFIG, states_trajectory

DURATION_S, SEED = 8.0, 5
WALKERS = 40
WALKER_ID0 = 10**6  # walker track ids, apart from the simulator's
# Before the smoother starts there are no poses to test tracks against, and the looks decide alone: the walkers
# come into view after the start.
WALKERS_FROM_S = 2.5


def _walker_tracks(T_W_B, t_ns: np.ndarray, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per frame, `(ids, xy)` of walkers 2-8 m ahead of the start that cross the view at 0.8-1.5 m/s, seen from
    `WALKERS_FROM_S` on."""
    T_W_C0 = T_W_B(0.0) @ EUROC_T_B_C0
    start_C = np.column_stack([rng.uniform(-3, 3, WALKERS), rng.uniform(-1, 1, WALKERS), rng.uniform(2, 8, WALKERS)])
    ahead = start_C @ T_W_C0[:3, :3].T + T_W_C0[:3, 3]
    speed = rng.choice([-1, 1], WALKERS) * rng.uniform(0.8, 1.5, WALKERS)
    velocity = np.outer(speed, T_W_C0[:3, 0])  # across the first view
    frames = []
    for t in t_ns * 1e-9:
        p_W = ahead + t * velocity
        T_C_W = np.linalg.inv(T_W_B(t) @ EUROC_T_B_C0)
        p_C = p_W @ T_C_W[:3, :3].T + T_C_W[:3, 3]
        xy = p_C[:, :2] / p_C[:, 2:] + rng.normal(0, 1.0 / NOMINAL_FOCAL_PX, (WALKERS, 2))
        seen = (p_C[:, 2] > 0.5) & (np.abs(xy) < 0.8).all(axis=1) & (t >= WALKERS_FROM_S)
        frames.append((WALKER_ID0 + np.flatnonzero(seen), xy[seen]))
    return frames


def _probs(p_moving: np.ndarray) -> np.ndarray:
    return np.column_stack([np.zeros_like(p_moving), p_moving, 1 - p_moving])


def make_street() -> tuple[list[FrameObservations], np.ndarray, object, object]:
    """Frames with static tracks (a third of them looking movable) and walkers (half looking static)."""
    traj = make_trajectory("handheld", DURATION_S, seed=SEED, static_start_s=1.0)
    imu = simulate_imu(traj, EUROC_IMU_NOISE, seed=SEED)
    points = make_world("static", seed=SEED).sample_static_points(20000, seed=SEED)
    static = simulate_tracks(
        traj.T_W_B, DURATION_S, EUROC_T_B_C0, points, seed=SEED, config=TrackSimConfig(max_tracks=60)
    )
    rng = np.random.default_rng(SEED)
    walkers = _walker_tracks(traj.T_W_B, frame_times_ns(DURATION_S, 20.0), rng)
    frames = []
    for obs, (w_ids, w_xy) in zip(static, walkers, strict=True):
        parked = obs.track_ids % 3 == 0  # look movable: P(moving) 0.9
        billboard = w_ids % 2 == 0  # look static: P(moving) 0.05
        p_moving = np.concatenate([np.where(parked, 0.9, 0.05), np.where(billboard, 0.05, 0.9)])
        ids = np.concatenate([obs.track_ids, w_ids])
        frames.append(FrameObservations(obs.t_ns, ids, np.vstack([obs.xy, w_xy]), _probs(p_moving)))
    return frames, imu.imu, traj, points


@pytest.fixture(scope="module")
def street() -> tuple[list[FrameObservations], np.ndarray, object, object]:
    """The street of `make_street`, made once."""
    return make_street()


def _run(frames: list[FrameObservations], imu, motion_evidence: bool):
    est = VioEstimator(EUROC_T_B_C0, NOMINAL_FOCAL_PX, EUROC_IMU_NOISE, SYNTHETIC_CONFIG, None, motion_evidence)
    est.add_imu(imu)
    states, used = [], []
    for frame in frames:
        states += est.add_frame(frame)
        used.append(est.admitted_ids)
    return est, states, used


def _ate(traj, states) -> float:
    gt_t = np.arange(0.0, DURATION_S + 1e-9, 0.05)
    gt = Trajectory.from_T(gt_t, np.stack([traj.T_W_B(t) for t in gt_t]))
    return evaluate(gt, states_trajectory(states), align="se3")["ate"]["rmse"]


@pytest.fixture(scope="module")
def runs(street) -> dict:
    """The street with the belief, and without it on what the appearance filter keeps (P(moving) < 0.25)."""
    frames, imu, traj, _ = street
    out = {}
    for name, given, evidence in [
        ("belief", frames, True),
        ("looks", [f.subset(f.class_probs[:, 1] < 0.25) for f in frames], False),
    ]:
        est, states, used = _run(given, imu, evidence)
        out[name] = (est, _ate(traj, states), np.concatenate(used[len(used) // 2 :]))  # the second half's ids
    return out


def test_the_belief_admits_static_tracks_that_look_movable_and_evicts_walkers_that_look_static(runs) -> None:
    est, ate, used = runs["belief"]
    walkers = used >= WALKER_ID0
    assert walkers.mean() < 0.002
    parked = ~walkers & (used % 3 == 0)
    assert parked.sum() > 0  # static tracks that look movable and were seen with parallax earned their way in
    summary = est.report().motion_belief
    assert summary["evicted"] > 0 and summary["admitted_on_evidence"] > 0
    assert ate <= runs["looks"][1]


def test_without_evidence_the_looks_decide_and_the_billboards_get_in(runs) -> None:
    est, _, used = runs["looks"]
    assert (used >= WALKER_ID0).mean() > 0.005  # the static-looking walkers
    assert not np.any((used < WALKER_ID0) & (used % 3 == 0))  # no parked car
    assert est.report().motion_belief is None

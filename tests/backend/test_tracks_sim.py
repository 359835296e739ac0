"""Simulated feature tracks: exact projection, outlier share, lifetimes and blackouts."""

from __future__ import annotations

import numpy as np

from mdvio.calib.euroc_defaults import EUROC_T_B_C0
from mdvio.datasets.synthetic.motion import make_trajectory
from mdvio.datasets.synthetic.tracks import TrackSimConfig, simulate_tracks


def _points(rng: np.random.Generator, traj) -> np.ndarray:
    centre = np.mean([traj.T_W_B(t)[:3, 3] for t in np.linspace(0, traj.duration_s, 20)], axis=0)
    return centre + rng.uniform(-40, 40, size=(4000, 3)) * [1, 1, 0.3]


def test_noise_free_tracks_are_exact_projections(rng):
    traj = make_trajectory("car", 3.0, seed=1)
    pts = _points(rng, traj)
    frames = simulate_tracks(traj.T_W_B, 3.0, EUROC_T_B_C0, pts, seed=1, config=TrackSimConfig(pixel_noise_px=0.0))
    assert len(frames) == 61 and all(len(f.track_ids) == 80 for f in frames)
    # A track id follows one point: triangulating from two frames' exact rays must meet (zero ray distance).
    f0, f1 = frames[0], frames[10]
    ids, i0, i1 = np.intersect1d(f0.track_ids, f1.track_ids, return_indices=True)
    assert len(ids) > 10
    T0, T1 = traj.T_W_B(0.0) @ EUROC_T_B_C0, traj.T_W_B(0.5) @ EUROC_T_B_C0
    d0 = np.c_[f0.xy[i0], np.ones(len(ids))] @ T0[:3, :3].T
    d1 = np.c_[f1.xy[i1], np.ones(len(ids))] @ T1[:3, :3].T
    n = np.cross(d0, d1)
    gap = np.abs(n @ (T1[:3, 3] - T0[:3, 3])) / np.linalg.norm(n, axis=1)
    assert np.max(gap) < 1e-9


def test_outlier_fraction_and_blackout(rng):
    traj = make_trajectory("car", 4.0, seed=2)
    pts = _points(rng, traj)
    cfg = TrackSimConfig(pixel_noise_px=0.0, outlier_fraction=0.2, blackouts_s=((1.0, 2.0),))
    noisy = simulate_tracks(traj.T_W_B, 4.0, EUROC_T_B_C0, pts, seed=5, config=cfg)
    clean = simulate_tracks(traj.T_W_B, 4.0, EUROC_T_B_C0, pts, seed=5, config=TrackSimConfig(pixel_noise_px=0.0))
    assert all(len(f.track_ids) == 0 for f in noisy if 1.0 <= f.t_ns * 1e-9 < 2.0)
    assert len(noisy[45].track_ids) > 0  # tracks come back after the blackout, with new ids
    assert noisy[45].track_ids.min() > max(f.track_ids.max() for f in noisy[:20])
    # The first frame draws the same tracks in both runs: the share of moved observations is the outlier fraction.
    np.testing.assert_array_equal(noisy[0].track_ids, clean[0].track_ids)
    moved = np.linalg.norm(noisy[0].xy - clean[0].xy, axis=1) > 1e-9
    assert abs(moved.mean() - 0.2) < 0.1  # binomial, 80 draws: sd 0.045


def test_outliers_leave_the_noise_draw_alone(rng):
    # Outliers drawn from the noise stream would make an outlier run another noise realisation altogether, so a
    # clean and an outlier run (bench/bench_backend_seeds.py --outliers 0.05) would compare the draws, not the
    # outliers: every observation that is not an outlier is the clean run's, bit for bit, over the whole sequence.
    traj = make_trajectory("handheld", 6.0, seed=4)
    pts = _points(rng, traj)
    clean = simulate_tracks(traj.T_W_B, 6.0, EUROC_T_B_C0, pts, seed=4, config=TrackSimConfig())
    noisy = simulate_tracks(traj.T_W_B, 6.0, EUROC_T_B_C0, pts, seed=4, config=TrackSimConfig(outlier_fraction=0.05))
    moved = same = 0
    for c, n in zip(clean, noisy, strict=True):
        np.testing.assert_array_equal(c.track_ids, n.track_ids)  # same tracks, same lifetimes
        d = np.linalg.norm(c.xy - n.xy, axis=1)
        moved += int((d > 0).sum())
        same += int((d == 0).sum())
    assert abs(moved / (moved + same) - 0.05) < 0.01

"""The smart-factor book at the window edge: a settled factor's track becomes a landmark, an unsettled one not."""

import gtsam
import numpy as np
from gtsam.symbol_shorthand import L, X

from mdvio.backend.config import VisionConfig
from mdvio.backend.estimator import NOMINAL_FOCAL_PX
from mdvio.backend.smart_factor_book import GraphEdits, SmartFactorBook

P_W = np.array([0.5, -0.2, 5.0])  # one point 5 m ahead of a camera sliding sideways


def _pose(k: int, shift: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = 0.2 * k + shift
    return T


def _xy(k: int, point: np.ndarray = P_W) -> np.ndarray:
    p_C = point - _pose(k)[:3, 3]
    return (p_C[:2] / p_C[2])[None]


def _book_with_one_factor() -> SmartFactorBook:
    book = SmartFactorBook(np.eye(4), NOMINAL_FOCAL_PX, VisionConfig(keep_max_chi2_per_obs=0.3))
    for k in range(4):
        book.add_observations(k, np.array([7]), _xy(k))
    plan = book.plan({k: _pose(k) for k in range(4)})
    assert plan.track_ids == [7]
    book.commit(plan, [0])
    return book


def _values(shift_of_pose_2: float) -> gtsam.Values:
    values = gtsam.Values()
    for k in range(4):
        values.insert(X(k), gtsam.Pose3(_pose(k, shift_of_pose_2 if k == 2 else 0.0)))
    return values


def _to_landmark(book: SmartFactorBook, values: gtsam.Values) -> GraphEdits:
    edits = book.landmark_leaving(1, values, {0: 0.0, 1: 0.1, 2: 0.2, 3: 0.3})
    assert values.size() == 4  # the estimate is only read
    return edits


def test_settled_factor_becomes_a_landmark_with_the_leaving_keyframe():
    book = _book_with_one_factor()
    edits = _to_landmark(book, _values(0.0))
    assert edits.remove_indices == [0] and book.n_landmarks == 1 and book.tracks[7].landmark
    assert edits.factors.size() == 4  # one projection factor per observation, on X(k) and L(7)
    assert set(edits.factors.at(3).keys()) == {X(3), L(7)}
    np.testing.assert_allclose(edits.values.atPoint3(L(7)), P_W, atol=1e-6)  # the DLT point
    assert edits.stamps == {L(7): 0.3}  # stamped with its newest keyframe: marginalised when that leaves
    assert edits.factors.error(_merged(edits.values, _values(0.0))) < 1e-9  # exact observations: zero error


def _merged(a: gtsam.Values, b: gtsam.Values) -> gtsam.Values:
    out = gtsam.Values(a)
    out.insert(b)
    return out


def test_unsettled_factor_is_shortened_not_made_a_landmark():
    book = _book_with_one_factor()
    # pose 2 off by 5 cm: ~4.6 px of reprojection error at 460 px, far from settled at 2 px sigma
    edits = _to_landmark(book, _values(0.05))
    assert edits.remove_indices == [] and edits.factors.size() == 0 and edits.values.size() == 0
    assert book.n_landmarks == 0 and book.tracks[7].factor_index == 0 and not book.tracks[7].landmark


def test_landmark_takes_later_observations_and_gates_outliers():
    book = _book_with_one_factor()
    estimate = _merged(_to_landmark(book, _values(0.0)).values, _values(0.0))
    book.add_observations(4, np.array([7]), _xy(4))
    edits = book.extend_landmarks(4, _pose(4), estimate, gtsam.Values(), 0.4)
    assert edits.factors.size() == 1 and edits.stamps == {L(7): 0.4} and book.n_outliers == 0
    assert edits.values.size() == 0 and edits.remove_indices == []
    book.add_observations(5, np.array([7]), _xy(5, P_W + [0.1, 0.0, 0.0]))  # 10 cm off at 5 m: ~9 px
    edits = book.extend_landmarks(5, _pose(5), estimate, gtsam.Values(), 0.5)
    assert edits.factors.size() == 0 and edits.stamps == {} and book.n_outliers == 1


def test_landmark_made_in_the_same_update_takes_that_keyframes_observation():
    book = _book_with_one_factor()
    made = _to_landmark(book, _values(0.0)).values  # not in the estimate until the update has run
    book.add_observations(4, np.array([7]), _xy(4))
    edits = book.extend_landmarks(4, _pose(4), _values(0.0), made, 0.4)
    assert edits.factors.size() == 1 and set(edits.factors.at(0).keys()) == {X(4), L(7)}
    assert edits.stamps == {L(7): 0.4} and book.tracks[7].landmark and made.size() == 1


def test_track_whose_landmark_left_starts_a_new_factor():
    book = _book_with_one_factor()
    _to_landmark(book, _values(0.0))
    book.add_observations(4, np.array([7]), _xy(4))
    edits = book.extend_landmarks(4, _pose(4), _values(0.0), gtsam.Values(), 0.4)  # no L(7) any more
    rec = book.tracks[7]
    assert edits.factors.size() == 0 and not rec.landmark and list(rec.obs) == [4] and rec.dirty


def test_track_budget_keeps_the_longest_lived_tracks():
    book = SmartFactorBook(np.eye(4), NOMINAL_FOCAL_PX, VisionConfig(max_tracks_per_keyframe=2))
    book.add_observations(0, np.array([9, 3, 5]), np.array([[0.1, 0.0], [0.2, 0.0], [0.3, 0.0]]))
    assert sorted(book.tracks) == [3, 5]  # the frontend's ids grow with time: 9 is the youngest
    np.testing.assert_allclose(book.tracks[3].obs[0], [0.2, 0.0])


def _observed(T_C_W: np.ndarray, points: np.ndarray, noise_px: float, seed: int) -> np.ndarray:
    """Normalised observations `(T, K, 2)` of `points (T, 3)` by cameras `T_C_W (K, 4, 4)`, with pixel noise."""
    p_C = np.einsum("kij,tj->tki", T_C_W[:, :3, :3], points) + T_C_W[:, :3, 3]
    xy = p_C[..., :2] / p_C[..., 2:]
    return xy + np.random.default_rng(seed).normal(0.0, noise_px / NOMINAL_FOCAL_PX, xy.shape)


def _T_C_W(R_W_C: np.ndarray, c_W: np.ndarray | None = None) -> np.ndarray:
    """The world-to-camera pose of a camera with orientation `R_W_C` and centre `c_W` (the origin by default)."""
    T = np.eye(4)
    T[:3, :3] = R_W_C.T
    T[:3, 3] = 0.0 if c_W is None else -R_W_C.T @ c_W
    return T


def _scene(near_m: float, far_m: float) -> np.ndarray:
    """40 points ahead of the cameras `(40, 3)`, seeded, at depths between `near_m` and `far_m`."""
    rng = np.random.default_rng(3)
    return np.c_[rng.uniform(-2, 2, (40, 2)), rng.uniform(near_m, far_m, 40)]


def test_a_point_at_infinity_is_told_from_a_little_parallax():
    # The no-parallax state asks whether a track fits a point at infinity. A camera turning about its centre gives
    # tracks that do, noise and all; one setting off slowly from rest gives near-exact tracks a pixel or two of true
    # parallax, which is within the outlier threshold but a finite point fits many times better.
    book = SmartFactorBook(np.eye(4), NOMINAL_FOCAL_PX, VisionConfig())
    points = _scene(4.0, 8.0)
    turning, sliding = [], []
    for k in range(6):
        R = gtsam.Rot3.Ypr(np.radians(0.6 * k), np.radians(0.2 * k), 0.0).matrix()
        turning.append(_T_C_W(R))
        sliding.append(_T_C_W(R, np.array([0.004 * k, 0.0, 0.0])))  # 2 cm over the window: ~1-2 px at 4-8 m
    mask = np.ones((40, 6), bool)
    for T_C_W, noise_px, fits in ((turning, 0.7, True), (sliding, 0.01, False)):
        T_C_W = np.stack(T_C_W)
        xy = _observed(T_C_W, points, noise_px, seed=4)
        share = book._fits_infinity(np.broadcast_to(T_C_W, (40, 6, 4, 4)), xy, mask).mean()
        assert share > 0.9 if fits else share < 0.1


def test_a_window_without_parallax_stays_so_while_its_positions_are_dead_reckoning():
    # Turning in place, the window's positions are dead reckoning: metres of made-up baseline (the 60 s real footage
    # of bench/make_rotation_footage.py). With the estimate's rotation a little off (0.05 deg a keyframe, within
    # the outlier threshold), a finite point along that baseline fits the tracks better than infinity: the finite
    # fit, asked, would turn the state off. It guards the way in only: a window in the state does not ask it.
    book = SmartFactorBook(np.eye(4), NOMINAL_FOCAL_PX, VisionConfig())
    points = _scene(3.0, 6.0)
    true, estimated = [], []
    for k in range(6):
        true.append(_T_C_W(gtsam.Rot3.Ypr(0.0, np.radians(1.0 * k), np.radians(0.3 * k)).matrix()))
        R_est = gtsam.Rot3.Ypr(0.0, np.radians(1.05 * k), np.radians(0.3 * k)).matrix()
        estimated.append(_T_C_W(R_est, np.array([0.3 * k, 0.0, 0.0])))  # 1.5 m over the window; truly still
    xy = _observed(np.stack(true), points, 0.3, seed=4)
    mask = np.ones((40, 6), bool)
    poses = np.broadcast_to(np.stack(estimated), (40, 6, 4, 4))
    entering = book._fits_infinity(poses, xy, mask).mean()
    staying = book._fits_infinity(poses, xy, mask, finite_test=False).mean()
    assert entering < book.config.no_parallax_share <= staying
    still = poses.copy()
    still[..., :3, 3] = 0.0  # the same rotations, no baseline: infinity fits, asked or not
    assert book._fits_infinity(still, xy, mask).mean() >= book.config.no_parallax_share


def test_window_points_are_the_factors_triangulated_and_the_landmarks_estimated():
    book = _book_with_one_factor()
    values = _values(0.0)
    np.testing.assert_allclose(book.window_points(values), [P_W], atol=1e-6)  # the smart factor's track, by DLT
    edits = _to_landmark(book, values)
    values.insert(edits.values)
    moved = P_W + np.array([0.0, 0.0, 0.5])  # the landmark variable's estimate is what the window shows
    values.update(L(7), gtsam.Point3(*moved))
    np.testing.assert_allclose(book.window_points(values), [moved], atol=1e-9)
    assert values.size() == 5  # only read

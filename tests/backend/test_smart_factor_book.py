"""The smart-factor book at the window edge: a settled factor's track becomes a landmark, an unsettled one not."""

import gtsam
import numpy as np
from gtsam.symbol_shorthand import L, X

from mdvio.backend.config import VisionConfig
from mdvio.backend.estimator import NOMINAL_FOCAL_PX
from mdvio.backend.smart_factor_book import SmartFactorBook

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


def _to_landmark(book: SmartFactorBook, values: gtsam.Values):
    graph, new_values, stamps = gtsam.NonlinearFactorGraph(), gtsam.Values(), {}
    removed = book.landmark_leaving(1, values, graph, new_values, stamps, {0: 0.0, 1: 0.1, 2: 0.2, 3: 0.3})
    return removed, graph, new_values, stamps


def test_settled_factor_becomes_a_landmark_with_the_leaving_keyframe():
    book = _book_with_one_factor()
    removed, graph, new_values, stamps = _to_landmark(book, _values(0.0))
    assert removed == [0] and book.n_landmarks == 1 and book.tracks[7].landmark
    assert graph.size() == 4  # one projection factor per observation, on X(k) and L(7)
    assert set(graph.at(3).keys()) == {X(3), L(7)}
    np.testing.assert_allclose(new_values.atPoint3(L(7)), P_W, atol=1e-6)  # the DLT point
    assert stamps == {L(7): 0.3}  # stamped with its newest keyframe: marginalised when that leaves
    assert graph.error(_merged(new_values, _values(0.0))) < 1e-9  # exact observations: zero error


def _merged(a: gtsam.Values, b: gtsam.Values) -> gtsam.Values:
    out = gtsam.Values(a)
    out.insert(b)
    return out


def test_unsettled_factor_is_shortened_not_made_a_landmark():
    book = _book_with_one_factor()
    # pose 2 off by 5 cm: ~4.6 px of reprojection error at 460 px, far from settled at 2 px sigma
    removed, graph, new_values, _ = _to_landmark(book, _values(0.05))
    assert removed == [] and graph.size() == 0 and new_values.size() == 0
    assert book.n_landmarks == 0 and book.tracks[7].factor_index == 0 and not book.tracks[7].landmark


def test_landmark_takes_later_observations_and_gates_outliers():
    book = _book_with_one_factor()
    _, _, new_values, _ = _to_landmark(book, _values(0.0))
    estimate = _merged(new_values, _values(0.0))
    book.add_observations(4, np.array([7]), _xy(4))
    graph, stamps = gtsam.NonlinearFactorGraph(), {}
    book.extend_landmarks(4, _pose(4), estimate, gtsam.Values(), graph, stamps, 0.4)
    assert graph.size() == 1 and stamps == {L(7): 0.4} and book.n_outliers == 0
    book.add_observations(5, np.array([7]), _xy(5, P_W + [0.1, 0.0, 0.0]))  # 10 cm off at 5 m: ~9 px
    graph, stamps = gtsam.NonlinearFactorGraph(), {}
    book.extend_landmarks(5, _pose(5), estimate, gtsam.Values(), graph, stamps, 0.5)
    assert graph.size() == 0 and stamps == {} and book.n_outliers == 1


def test_track_whose_landmark_left_starts_a_new_factor():
    book = _book_with_one_factor()
    _to_landmark(book, _values(0.0))
    book.add_observations(4, np.array([7]), _xy(4))
    graph = gtsam.NonlinearFactorGraph()
    book.extend_landmarks(4, _pose(4), _values(0.0), gtsam.Values(), graph, {}, 0.4)  # no L(7) any more
    rec = book.tracks[7]
    assert graph.size() == 0 and not rec.landmark and list(rec.obs) == [4] and rec.dirty


def test_track_budget_keeps_the_longest_lived_tracks():
    book = SmartFactorBook(np.eye(4), NOMINAL_FOCAL_PX, VisionConfig(max_tracks_per_keyframe=2))
    book.add_observations(0, np.array([9, 3, 5]), np.array([[0.1, 0.0], [0.2, 0.0], [0.3, 0.0]]))
    assert sorted(book.tracks) == [3, 5]  # the frontend's ids grow with time: 9 is the youngest
    np.testing.assert_allclose(book.tracks[3].obs[0], [0.2, 0.0])

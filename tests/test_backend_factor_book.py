"""The smart-factor book at the window edge: a settled factor is frozen (linearised), an unsettled one is not."""

from dataclasses import replace

import gtsam
import numpy as np
from gtsam.symbol_shorthand import X

from backend.config import BackendConfig
from backend.smart_factor_book import SmartFactorBook

P_W = np.array([0.5, -0.2, 5.0])  # one point 5 m ahead of a camera sliding sideways


def _pose(k: int, shift: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = 0.2 * k + shift
    return T


def _book_with_one_factor() -> SmartFactorBook:
    book = SmartFactorBook(np.eye(4), replace(BackendConfig(), keep_max_chi2_per_obs=0.3))
    for k in range(4):
        p_C = P_W - _pose(k)[:3, 3]
        book.add_observations(k, np.array([7]), (p_C[:2] / p_C[2])[None])
    plan = book.plan({k: _pose(k) for k in range(4)})
    assert plan.track_ids == [7]
    book.commit(plan, [0])
    return book


def _values(shift_of_pose_2: float) -> gtsam.Values:
    values = gtsam.Values()
    for k in range(4):
        values.insert(X(k), gtsam.Pose3(_pose(k, shift_of_pose_2 if k == 2 else 0.0)))
    return values


def test_settled_factor_is_frozen_with_the_leaving_keyframe():
    book, graph = _book_with_one_factor(), gtsam.NonlinearFactorGraph()
    assert book.freeze_leaving(1, _values(0.0), graph) == [0]
    assert graph.size() == 1 and book.n_frozen == 1 and not book.tracks[7].obs  # the track starts afresh


def test_unsettled_factor_is_shortened_not_frozen():
    book, graph = _book_with_one_factor(), gtsam.NonlinearFactorGraph()
    # pose 2 off by 5 cm: ~4.6 px of reprojection error at 460 px, far from settled at 2 px sigma
    assert book.freeze_leaving(1, _values(0.05), graph) == []
    assert graph.size() == 0 and book.n_frozen == 0 and book.tracks[7].factor_index == 0

"""The motion belief: looks as the prior, geometry as the evidence, admission with hysteresis."""

from __future__ import annotations

import numpy as np

from mdvio.backend.config import MotionConfig
from mdvio.backend.motion_belief import MotionBelief


def _probs(p_moving: list[float]) -> np.ndarray:
    p = np.asarray(p_moving)
    return np.stack([np.zeros_like(p), p, 1 - p], axis=1)


def test_without_evidence_the_looks_decide_as_the_appearance_filter_does() -> None:
    """admit_at 0.75 on P(static) = 1 - P(moving) is the appearance filter's drop at P(moving) >= 0.25."""
    belief = MotionBelief(MotionConfig())
    keep, entered, left = belief.admit(np.arange(4), _probs([0.05, 0.2, 0.3, 0.9]))
    assert keep.tolist() == [True, True, False, False]
    assert entered == [0, 1] and left == []


def test_a_parked_car_earns_its_way_in_and_a_mover_that_looks_static_is_evicted() -> None:
    belief = MotionBelief(MotionConfig())
    ids, probs = np.array([7, 8]), _probs([0.95, 0.05])  # 7 looks moving (a parked car), 8 looks static
    assert belief.admit(ids, probs)[0].tolist() == [False, True]
    entered_at = left_at = None
    for step in range(1, 30):
        belief.update(ids, np.array([5.0, -8.0]))  # 7's geometry is static, 8's moves
        keep, entered, left = belief.admit(ids, probs)
        entered_at = step if 7 in entered else entered_at
        left_at = step if 8 in left else left_at
    assert keep.tolist() == [True, False]
    assert entered_at is not None and 8 <= entered_at <= 20  # trust takes a second or two of consistent tests
    assert left_at is not None and left_at <= 3
    assert belief.summary() == {"admitted_on_evidence": 1, "evicted": 1}


def test_between_the_two_bounds_a_track_keeps_its_state() -> None:
    belief = MotionBelief(MotionConfig(admit_at=0.75, evict_below=0.4))
    ids = np.array([1, 2])
    belief.admit(ids[:1], _probs([0.1]))  # 1 admitted; 2 never was
    keep = belief.gate(ids, _probs([0.5, 0.5]))  # both at P(static) 0.5: between the bounds
    assert keep.tolist() == [True, False]
    assert belief.admitted == {1}  # gate changes nothing


def test_old_evidence_fades_so_a_parked_car_that_drives_off_is_evicted() -> None:
    belief = MotionBelief(MotionConfig())
    ids, probs = np.array([3]), _probs([0.9])
    for _ in range(25):
        belief.update(ids, np.array([5.0]))
    assert belief.admit(ids, probs)[0].tolist() == [True]
    steps = 0
    while belief.admit(ids, probs)[0][0]:
        belief.update(ids, np.array([-5.0]))
        steps += 1
    assert steps <= 4


def test_no_classifier_starts_from_the_geometry_only_prior_and_rejections_count_against() -> None:
    belief = MotionBelief(MotionConfig(prior_without_classifier=0.9, outlier_penalty=1.0))
    assert belief.admit(np.array([5]), None)[0].tolist() == [True]
    belief.penalise([5], [3])
    assert belief.gate(np.array([5]), None).tolist() == [False]
    belief.forget_except(set())
    assert belief.evidence == {} and belief.admitted == set()

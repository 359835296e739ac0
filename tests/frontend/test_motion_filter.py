"""The motion filter: static-only, argmax or per-class drop thresholds, on/off, counts per class."""

from __future__ import annotations

import numpy as np

from mdvio.frontend.config import FilterConfig
from mdvio.frontend.motion_filter import DropRule, apply_motion_filter, predicted_class

PROBS = np.array(
    [
        [0.7, 0.2, 0.1],  # unstable
        [0.1, 0.6, 0.3],  # moving
        [0.2, 0.2, 0.6],  # static
        [0.3, 0.25, 0.45],  # static by argmax, below a 0.5 threshold
        [1 / 3, 1 / 3, 1 / 3],  # uncertain (oracle void)
    ]
)


def test_argmax_rule_keeps_static_and_counts_the_rest():
    keep, counts = apply_motion_filter(PROBS)
    assert keep.tolist() == [False, False, True, True, False]
    assert counts.seen == 5
    assert counts.dropped == {"unstable": 1, "moving": 1, "static": 0, "uncertain": 1}


def test_drop_rule_keeps_unsure_unstable_and_drops_likely_moving():
    probs = np.array([[0.7, 0.2, 0.1], [0.1, 0.35, 0.55], [0.8, 0.1, 0.1], [0.2, 0.2, 0.6]])
    keep, counts = apply_motion_filter(probs, rule=DropRule(unstable_at=0.75, moving_at=0.3))
    assert keep.tolist() == [True, False, False, True]
    assert counts.dropped == {"unstable": 1, "moving": 1, "static": 0, "uncertain": 0}


def test_config_without_bounds_is_the_argmax_rule_and_one_bound_never_drops_its_class():
    assert FilterConfig(drop_unstable_at=None, drop_moving_at=None).drop_rule is None
    rule = FilterConfig(drop_unstable_at=None, drop_moving_at=0.5).drop_rule
    assert apply_motion_filter(np.array([[1.0, 0.0, 0.0]]), rule=rule)[0].tolist() == [True]


def test_filter_off_keeps_everything():
    keep, counts = apply_motion_filter(PROBS, enabled=False)
    assert keep.all() and sum(counts.dropped.values()) == 0


def test_predicted_class_marks_ties():
    assert predicted_class(PROBS).tolist() == [0, 1, 2, 2, -1]
    assert predicted_class(np.zeros((0, 3))).shape == (0,)

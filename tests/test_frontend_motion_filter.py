"""The motion filter: static-only, argmax or threshold rule, on/off, counts per class."""

from __future__ import annotations

import numpy as np

from frontend.motion_filter import apply_motion_filter, predicted_class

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


def test_threshold_rule_is_stricter_and_drops_low_confidence_static():
    keep, counts = apply_motion_filter(PROBS, static_threshold=0.5)
    assert keep.tolist() == [False, False, True, False, False]
    assert counts.dropped["static"] == 1


def test_filter_off_keeps_everything():
    keep, counts = apply_motion_filter(PROBS, enabled=False)
    assert keep.all() and sum(counts.dropped.values()) == 0


def test_predicted_class_marks_ties():
    assert predicted_class(PROBS).tolist() == [0, 1, 2, 2, -1]
    assert predicted_class(np.zeros((0, 3))).shape == (0,)

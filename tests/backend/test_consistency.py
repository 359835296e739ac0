"""The consistency watch: hundredths of a degree of rotation correction a keyframe is a consistent window, tenths
for a second is a stretch where vision and the IMU disagree; the seconds after a start are not judged."""

from __future__ import annotations

import numpy as np
import pytest

from mdvio.backend.config import HealthConfig
from mdvio.backend.consistency import ConsistencyWatch


def _feed(watch: ConsistencyWatch, t0: float, t1: float, deg: float, rng: np.random.Generator) -> None:
    for t in np.arange(t0, t1, 0.1):  # keyframes at 10 Hz, the correction noisy around `deg`
        watch.add(float(t), float(abs(rng.normal(deg, deg / 3))))


def test_a_consistent_run_is_never_flagged(rng):
    watch = ConsistencyWatch(HealthConfig())
    watch.restart(0.0)
    _feed(watch, 0.1, 30.0, 0.03, rng)
    assert watch.intervals == [] and not watch.inconsistent and watch.median_deg < 0.05


def test_a_stretch_of_disagreement_is_marked_within_a_second_and_closed_after_it(rng):
    watch = ConsistencyWatch(HealthConfig())
    watch.restart(0.0)
    _feed(watch, 0.1, 10.0, 0.03, rng)
    _feed(watch, 10.0, 12.0, 0.5, rng)
    assert watch.inconsistent and 10.0 <= watch.intervals[0][0] <= 11.0
    assert not watch.unrecovered  # too short to call the run lost
    _feed(watch, 12.0, 15.0, 0.5, rng)
    assert watch.unrecovered
    _feed(watch, 15.0, 20.0, 0.03, rng)
    (stretch,) = watch.intervals
    assert not watch.inconsistent and 14.5 <= stretch[1] <= 16.0 and 3.5 <= watch.inconsistent_s <= 6.0


def test_the_seconds_after_a_start_are_not_judged(rng):
    watch = ConsistencyWatch(HealthConfig(consistency_settle_s=2.0))
    watch.restart(5.0)
    _feed(watch, 5.1, 7.0, 1.0, rng)  # a start converging
    assert watch.intervals == [] and watch.median_deg is None
    _feed(watch, 7.0, 9.0, 1.0, rng)
    assert watch.inconsistent
    watch.restart(9.0)  # a re-initialisation ends the stretch: what follows is judged afresh
    assert not watch.inconsistent and len(watch.intervals) == 1


def test_a_watch_flickering_most_of_the_run_never_settled(rng):
    watch = ConsistencyWatch(HealthConfig())
    watch.restart(0.0)
    _feed(watch, 0.1, 3.0, 0.03, rng)
    for t in np.arange(3.0, 18.0, 3.0):  # 2 s of disagreement, then a second of agreement, over and over
        _feed(watch, t, t + 2.0, 0.5, rng)
        _feed(watch, t + 2.0, t + 3.0, 0.01, rng)
    assert len(watch.intervals) == 5 and not watch.inconsistent and not watch.unrecovered
    assert watch.inconsistent_share > 0.5 and watch.mostly_inconsistent
    assert watch.judged_s == pytest.approx(18.0 - 2.0, abs=0.2)  # from the settle time on


def test_a_short_stretch_is_a_small_share(rng):
    watch = ConsistencyWatch(HealthConfig())
    watch.restart(0.0)
    _feed(watch, 0.1, 20.0, 0.03, rng)
    _feed(watch, 20.0, 21.0, 0.5, rng)
    _feed(watch, 21.0, 40.0, 0.03, rng)
    assert len(watch.intervals) == 1 and watch.inconsistent_share < 0.05 and not watch.mostly_inconsistent

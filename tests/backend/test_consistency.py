"""The consistency watch: hundredths of a degree of rotation correction a keyframe is a consistent window, tenths
for a second is a stretch where vision and the IMU disagree; the seconds after a start are not judged."""

from __future__ import annotations

import numpy as np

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

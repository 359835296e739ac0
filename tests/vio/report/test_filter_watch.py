"""The warning for a motion filter that drops nearly every corner (a classifier out of its domain)."""

import logging

import pytest

from mdvio.frontend.motion_filter import FilterCounts
from mdvio.frontend.weights import default_weights_path
from mdvio.vio.config import PipelineConfig
from mdvio.vio.pipeline.frame_loop import run_sequence
from mdvio.vio.report.filter_watch import FilterWatch
from mdvio.vio.report.run_report import RunReport
from tests.helpers import shared_path


def _counts(seen: int, moving: int) -> FilterCounts:
    counts = FilterCounts(seen=seen)
    counts.dropped["moving"] = moving
    return counts


def test_warns_once_when_most_corners_are_dropped():
    watch = FilterWatch(max_share=0.75, min_seen=1000)
    assert watch.check(_counts(500, 490)) is None  # too few corners yet to judge
    message = watch.check(_counts(600, 500))
    assert message is not None and "dropped 90 % of 1100 corners" in message and "'moving'" in message
    assert watch.check(_counts(100, 100)) is None  # once is enough
    assert abs(watch.dropped_share - 1090 / 1200) < 1e-12


def test_a_busy_but_plausible_street_does_not_warn():
    watch = FilterWatch()
    # 30 %: about what the dynamic preset's crowds make the filter drop, a busy street and no classifier fault
    assert all(watch.check(_counts(1000, 300)) is None for _ in range(5))


def _real_room(tmp_path, weights: str | None) -> RunReport:
    config = PipelineConfig()
    config.run.progress, config.frontend.classification.weights = False, weights
    return run_sequence(shared_path("euroc_v101_micro"), tmp_path, config)


def test_shipped_mdnet_keeps_the_real_room_and_does_not_warn(tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger="mdvio.vio.pipeline.frame_loop"):
        report = _real_room(tmp_path, None)
    frontend = report.frontend
    assert frontend.filter_dropped_share < 0.25  # nothing in the room moves
    assert frontend.tracks_per_frame_mean >= 120 and frontend.classified_frames <= frontend.frames / 3
    assert not any("the motion filter dropped" in r.message for r in caplog.records)


@pytest.mark.slow
def test_synthetic_only_weights_on_the_real_room_warn(tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger="mdvio.vio.pipeline.frame_loop"):
        report = _real_room(tmp_path, str(default_weights_path("cpu-hires")))
    assert report.frontend.filter_dropped_share > 0.75  # out of their domain: nearly all called moving
    assert sum("the motion filter dropped" in r.message for r in caplog.records) == 1

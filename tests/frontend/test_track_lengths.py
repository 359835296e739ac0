"""Track-length statistics (report.json's `frontend.track_length_frames`)."""

import numpy as np
import pytest

from mdvio.frontend.track_lengths import TrackLengths


def test_lengths_count_frames_per_track_id():
    lengths = TrackLengths()
    for ids in ([1, 2], [1, 2], [1, 3]):
        lengths.add(np.array(ids))
    s = lengths.summary()
    assert s["tracks"] == 3 and s["mean"] == pytest.approx(2.0) and s["median"] == 2.0
    assert s["observation_weighted_mean"] == pytest.approx((9 + 4 + 1) / 6, abs=0.01)


def test_exponential_lifetimes_weigh_twice_their_mean():
    # the simulated frontend's exponential lifetimes: an observation's track is 2x the mean track long
    rng = np.random.default_rng(0)
    lengths = TrackLengths()
    lengths.frames_per_track.update(dict(enumerate(rng.geometric(1 / 30, 20000).tolist())))
    s = lengths.summary()
    assert s["mean"] == pytest.approx(30, rel=0.03)
    assert s["observation_weighted_mean"] == pytest.approx(60, rel=0.05)


def test_no_frames_no_tracks():
    assert TrackLengths().summary() == {"tracks": 0}

"""MD-Net's pass in a thread (`inference.verdict_latency_frames`): the verdicts are the synchronous classifier's,
no corner reaches the observations before its verdict, a dropped one never, what a kept one saw while waiting is
handed over as backfill, and the outputs do not depend on how long the pass takes."""

from __future__ import annotations

import time

import cv2
import numpy as np

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.frontend import FrameStats, Frontend, build_frontend
from mdvio.tunables import replaced
from mdvio.types import FrameObservations

LATENCY = 2


def _frames(sequence, n: int) -> list[tuple[int, np.ndarray]]:
    return [(f.t_ns, cv2.imread(str(f.path), cv2.IMREAD_GRAYSCALE)) for f in open_euroc(sequence).frames(0)[:n]]


def _frontend(sequence, latency: int) -> Frontend:
    config = replaced(FrontendConfig(), inference={"verdict_latency_frames": latency, "torch_threads": 1})
    return build_frontend(open_euroc(sequence).cam0.camera, config)  # the packaged weights: a filter that keeps


def _run(
    frontend: Frontend, frames, every_track: list | None = None
) -> tuple[list[FrameObservations], list[FrameStats]]:
    """The frames' observations and stats; `every_track` gets each frame's `{id: pixel}` of all tracks, pending too."""
    out = []
    for t_ns, image in frames:
        out.append(frontend.process(t_ns, image))
        if every_track is not None:
            every_track.append(dict(zip(frontend.tracks.ids.tolist(), frontend.tracks.uv, strict=True)))
    frontend.close()
    return [o for o, _ in out], [s for _, s in out]


class _SlowPass:
    """The classifier, with each pass made slower than the frames between classification and verdict."""

    def __init__(self, classifier, delay_s: float) -> None:
        self.classifier, self.delay_s = classifier, delay_s
        self.name, self.probabilistic = classifier.name, classifier.probabilistic

    def analyse(self, image, t_ns):
        time.sleep(self.delay_s)
        return self.classifier.analyse(image, t_ns)


def test_verdicts_are_the_classifiers_and_nothing_unjudged_is_output(synthetic_dynamic_3s):
    frames = _frames(synthetic_dynamic_3s, 24)
    frontend = _frontend(synthetic_dynamic_3s, LATENCY)
    reference = _frontend(synthetic_dynamic_3s, 0).classifier  # the same weights, run synchronously
    images = dict(frames)
    pixels: list[dict] = []
    observations, stats = _run(frontend, frames, pixels)
    output = [set(o.track_ids.tolist()) for o in observations]
    judged: dict[int, int] = {}  # corner id -> the frame index its verdict arrived
    for i, s in enumerate(stats):
        if s.classified_t_ns is None or s.detected_uv is None:
            continue
        # the verdict: the synchronous pass over the classified frame, at the corners' pixels there
        expected = reference.analyse(images[s.classified_t_ns], s.classified_t_ns).class_probs_at(s.detected_uv)
        kept_rows = np.flatnonzero(s.detected_kept)
        np.testing.assert_allclose(
            observations[i].class_probs[np.isin(observations[i].track_ids, s.kept_ids)],
            expected[kept_rows],
            atol=1e-6,
        )
        judged.update({int(t): i for t in s.kept_ids})
        # a viewer draws them where they are on this frame: the kept ones at their tracks' pixels
        np.testing.assert_array_equal(s.detected_uv_now[kept_rows], [pixels[i][int(t)] for t in s.kept_ids])
        # what the admitted corners saw while waiting goes to the backend with this frame: frames k .. k+d-1
        back, ids, xy = observations[i].backfill
        assert set(ids.tolist()) <= set(s.kept_ids.tolist()) and set(back.tolist()) <= set(range(1, LATENCY + 1))
        for b, t, p in zip(back, ids, xy, strict=True):  # where they were then, undistorted, and not output then
            then = pixels[i - b][int(t)].astype(np.float64)[None]
            np.testing.assert_allclose(p, frontend.camera.undistort_points(then)[0], atol=1e-12)
            assert int(t) not in output[i - b]
    assert len(judged) > 50  # the street gives the filter corners to keep
    first_output = {}
    for i, ids in enumerate(output):
        for t in ids:
            first_output.setdefault(t, i)
    # a new corner is output from its verdict's frame on, never before; every output corner was judged
    new_ids = set(first_output) - output[0]
    assert all(first_output[t] == judged[t] for t in new_ids)
    # d frames after a classified frame its verdict arrives
    classified = [i for i, s in enumerate(stats) if s.classified]
    verdicts = [i for i, s in enumerate(stats) if s.classified_t_ns is not None]
    assert verdicts and all(i - LATENCY in classified for i in verdicts)


def test_outputs_do_not_depend_on_how_long_the_pass_takes(synthetic_dynamic_3s):
    frames = _frames(synthetic_dynamic_3s, 16)
    fast = _run(_frontend(synthetic_dynamic_3s, LATENCY), frames)[0]
    slow_frontend = _frontend(synthetic_dynamic_3s, LATENCY)
    slow_frontend.classifier = _SlowPass(slow_frontend.classifier, 0.3)
    slow = _run(slow_frontend, frames)[0]
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_array_equal(a.track_ids, b.track_ids)
        np.testing.assert_array_equal(a.xy, b.xy)
        np.testing.assert_array_equal(a.class_probs, b.class_probs)


def test_no_latency_keeps_the_pass_on_the_frame(synthetic_dynamic_3s):
    frontend = _frontend(synthetic_dynamic_3s, 0)
    assert frontend.verdicts is None
    _, stats = _run(frontend, _frames(synthetic_dynamic_3s, 4))
    assert stats[0].classified and stats[0].new_kept > 0 and all(s.classified_t_ns is None for s in stats)

"""What the camera records in hard motion: black or saturated frames in a blackout, blur in a fast pan; and the
`vio synth` flags that ask for them."""

from __future__ import annotations

import numpy as np
import pytest

from mdvio.classes import VOID
from mdvio.datasets.synthetic.hard_motion import WHIP_DURATION_S, WHIP_FIRST_S
from mdvio.datasets.synthetic.sequence import SynthConfig, make_scene, render_frame
from mdvio.vio.cli import main
from mdvio.vio.commands.synth import parse_spans


def test_a_blackout_is_black_or_saturated_with_void_labels():
    config = SynthConfig(seed=1, duration_s=6.0, blackouts=((2.0, 1.0, "dark"), (4.0, 0.5, "white")))
    scene = make_scene(config)
    for t_s, gray in ((2.5, 0), (4.2, 255)):
        frame = render_frame(scene, t_s, config)
        assert (frame.gray == gray).all()
        assert (frame.motion_labels == VOID).all() and (frame.moving_now == VOID).all()
    seen = render_frame(scene, 3.5, config)
    assert seen.gray.std() > 10 and (seen.motion_labels != VOID).any()


def test_motion_blur_smears_a_whip_pan_and_leaves_a_still_camera_alone():
    sharp = SynthConfig(seed=1, duration_s=10.0, motion="pan")
    blurred = SynthConfig(seed=1, duration_s=10.0, motion="pan", exposure_s=0.006)
    scene = make_scene(sharp)
    t_pan = WHIP_FIRST_S + WHIP_DURATION_S / 2  # the pan's fastest instant (no static start)
    a, b = render_frame(scene, t_pan, sharp).gray, render_frame(scene, t_pan, blurred).gray
    # a horizontal smear: far less horizontal gradient, the image itself still there
    grad = [np.abs(np.diff(img.astype(float), axis=1)).mean() for img in (a, b)]
    assert grad[1] < 0.8 * grad[0] and abs(a.mean() - b.mean()) < 5
    still = SynthConfig(seed=1, duration_s=10.0, motion="pan", static_start_s=5.0, exposure_s=0.006)
    assert (render_frame(scene, 1.0, still).gray == render_frame(scene, 1.0, sharp).gray).all()


def test_spans_parse_in_time_order_and_bad_ones_are_refused():
    assert parse_spans("--blackout", "30:2,10:1.5:white", ("dark", "white")) == (
        (10.0, 1.5, "white"),
        (30.0, 2.0, "dark"),
    )
    assert parse_spans("--stops", "20:10", ()) == ((20.0, 10.0, ""),)


@pytest.mark.parametrize(
    ("extra", "flag"),
    [
        (["--stops", "3:2,5:1"], "--stops"),  # a second stop before the first one has set off again
        (["--stops", "3"], "--stops"),
        (["--blackout", "1:0"], "--blackout"),
        (["--blackout", "1:1:grey"], "--blackout"),
        (["--exposure", "0.5"], "--exposure"),
        (["--motion", "spin"], "--motion"),
    ],
)
def test_bad_hard_motion_flags_exit_2_with_one_line(tmp_path, capsys, extra, flag):
    out = tmp_path / "seq"
    assert main(["synth", "--out", str(out), "--duration", "0.1", "--no-progress", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and flag in err
    assert not out.exists()

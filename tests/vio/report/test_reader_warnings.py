"""A reader's warnings reach the user once per run, and only about the cameras the run uses."""

import logging

from mdvio.vio.cli import main
from tests.helpers import shared_path


def _warnings(tmp_path, caplog, *flags: str) -> list[str]:
    euroc = shared_path("euroc_v101_micro")  # its cam1 lacks 4 images: a repair the reader counts
    with caplog.at_level(logging.WARNING):
        argv = ["run", "--sequence", str(euroc), "--out", str(tmp_path / "r"), "--max-frames", "8", "--quiet", *flags]
        code = main(argv)
    assert code in (0, 3)  # 8 frames may be too few to initialise (exit 3, "failed"): the log is the point here
    return [r.getMessage() for r in caplog.records if "cam1.missing_image" in r.getMessage()]


def test_reader_warnings_are_logged_once(tmp_path, caplog):
    assert len(_warnings(tmp_path, caplog, "--stereo")) == 1


def test_a_mono_run_says_nothing_about_the_right_camera(tmp_path, caplog):
    assert _warnings(tmp_path, caplog) == []

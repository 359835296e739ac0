"""A reader's warnings reach the user once per run, however often the run opens the sequence."""

import logging

from mdvio.vio.cli import main
from tests.conftest import shared_path


def test_reader_warnings_are_logged_once(tmp_path, caplog):
    euroc = shared_path("euroc_v101_micro")  # its cam1 lacks 4 images: a repair the reader counts
    with caplog.at_level(logging.WARNING):
        code = main(["run", "--sequence", str(euroc), "--out", str(tmp_path / "r"), "--max-frames", "8", "--quiet"])
    assert code in (0, 3)  # 8 frames may be too few to initialise (exit 3, "failed"): the log is the point here
    lines = [r.getMessage() for r in caplog.records if "cam1.missing_image" in r.getMessage()]
    assert len(lines) == 1, lines

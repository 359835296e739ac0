"""A reader's warnings reach the user once per run, however often the run opens the sequence."""

import logging

from mdvio.vio.cli import main
from tests.conftest import shared_path


def test_reader_warnings_are_logged_once(tmp_path, caplog):
    euroc = shared_path("euroc_v101_micro")  # its cam1 lacks 4 images: a repair the reader counts
    with caplog.at_level(logging.WARNING):
        assert (
            main(["run", "--sequence", str(euroc), "--out", str(tmp_path / "r"), "--max-frames", "8", "--quiet"]) == 0
        )
    lines = [r.getMessage() for r in caplog.records if "cam1.missing_image" in r.getMessage()]
    assert len(lines) == 1, lines

"""`vio --verbose` / `-v`: the info log shows, before or after the command; without it only warnings."""

import subprocess
import sys

import pytest

from mdvio.vio.cli import build_parser

SNIPPET = (
    "import logging, sys; from mdvio.vio.cli import configure_logging; configure_logging(sys.argv[1] == 'v'); "
    "logging.getLogger('mdvio.x').info('an info line'); logging.getLogger('mdvio.x').warning('a warning')"
)


@pytest.mark.parametrize("argv", [["-v", "eval"], ["eval", "--verbose"], ["--verbose", "eval", "-v"]])
def test_verbose_flag_is_taken_before_or_after_the_command(argv):
    assert build_parser().parse_args([*argv, "--gt", "a", "--est", "b"]).verbose is True


def test_without_the_flag_verbose_is_false():
    assert build_parser().parse_args(["eval", "--gt", "a", "--est", "b"]).verbose is False


@pytest.mark.parametrize("verbose", [True, False])
def test_info_lines_show_only_when_verbose(verbose):
    result = subprocess.run(
        [sys.executable, "-c", SNIPPET, "v" if verbose else "q"], capture_output=True, text=True, timeout=60
    )
    assert ("INFO mdvio.x: an info line" in result.stderr) is verbose
    assert result.stderr.splitlines()[-1].endswith("a warning")

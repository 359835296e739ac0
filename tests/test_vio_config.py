"""The built-in configuration: printable as YAML, overridable by a file, strict about unknown keys."""

import re

import pytest
import yaml

from mdvio.errors import InputError
from mdvio.vio.cli import main
from mdvio.vio.config import config_to_yaml, load_config


def test_show_round_trips_through_yaml(tmp_path):
    text = config_to_yaml(load_config())
    shown = yaml.safe_load(text)
    assert set(shown) == {"run", "frontend", "backend"}
    path = tmp_path / "same.yaml"
    path.write_text(text)
    assert load_config(path) == load_config()


def test_override_changes_only_named_keys(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("frontend:\n  fast_threshold: 12\nbackend:\n  window:\n    lag_s: 4\n")
    config, default = load_config(path), load_config()
    assert config.frontend.fast_threshold == 12 and config.backend.window.lag_s == 4.0
    assert isinstance(config.backend.window.lag_s, float)
    assert config.frontend.max_features == default.frontend.max_features


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("frontend:\n  no_such_knob: 1\n", "unknown key 'no_such_knob'"),
        ("nope:\n  a: 1\n", "unknown section 'nope'"),
        ("frontend:\n  fast_threshold: fast\n", "expected a number"),
        ("frontend: [1, 2]\n", "must be a mapping"),
        ("frontend: {fast_threshold: 1\n", "not valid YAML"),
        ("backend:\n  imu: {no_such_knob: 1}\n", r"backend\.imu: unknown key 'no_such_knob'"),
        ("backend:\n  imu: 5\n", "section 'imu' must be a mapping"),
        # a flat key of the old layout would otherwise be ignored silently: it names its new section
        ("backend:\n  lag_s: 3\n", "key 'lag_s' moved to section 'window'"),
    ],
)
def test_bad_config_names_file_and_key(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as err:
        load_config(path)
    assert str(path) in str(err.value)


def test_config_command_prints_comments(capsys):
    assert main(["config", "--show"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^  fast_threshold: \d+  # \S", out, re.MULTILINE)
    assert re.search(r"^  window:  # \S", out, re.MULTILINE)
    assert re.search(r"^    lag_s: [\d.]+  # \S", out, re.MULTILINE)
    assert "focal_px" not in out  # calibration, not a tunable

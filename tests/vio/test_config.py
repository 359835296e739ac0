"""The built-in configuration: printable as YAML, overridable by a file, strict about unknown keys."""

import dataclasses
import re

import pytest
import yaml

from mdvio.errors import InputError, InvalidValueError, MdvioError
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
    with pytest.raises(MdvioError, match=match) as err:
        load_config(path)
    assert str(path) in str(err.value)


def test_config_command_prints_comments(capsys):
    assert main(["config", "--show"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^  fast_threshold: \d+  # \S", out, re.MULTILINE)
    assert re.search(r"^  window:  # \S", out, re.MULTILINE)
    assert re.search(r"^    lag_s: [\d.]+  # \S", out, re.MULTILINE)
    assert "focal_px" not in out  # calibration, not a tunable


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("backend:\n  window: {lag_s: 1.0}\n", r"backend\.moving_start\.init_window_s .* must be shorter"),
        ("backend:\n  window: {lag_s: .nan}\n", r"backend\.window\.lag_s: must be a finite number"),
        ("backend:\n  vision: {pixel_sigma_px: -1}\n", r"backend\.vision\.pixel_sigma_px: must be > 0"),
        ("frontend:\n  descriptor: 5\n", r"frontend\.descriptor: 5 is not one of mdnet, orb, freak, none"),
        ("frontend:\n  verify_reference: middle\n", r"frontend\.verify_reference: 'middle' is not one of"),
        ("frontend:\n  drop_moving_at: .nan\n", r"frontend\.drop_moving_at: must be a finite number"),
        ("frontend:\n  drop_unstable_at: 1.5\n", r"frontend\.drop_unstable_at: must be <= 1"),
        ("frontend:\n  fast_threshold: 12.5\n", r"frontend\.fast_threshold: expected a whole number"),
        ("run:\n  max_frames: ten\n", r"run\.max_frames: expected a number, got 'ten'"),
        ("run:\n  max_frames: 0\n", r"run\.max_frames: must be > 0"),
        ("run:\n  backend_lag_frames: -1\n", r"run\.backend_lag_frames: must be >= 0"),
        ("run:\n  classifier: foo\n", r"run\.classifier: 'foo' is not one of mdnet, oracle, motion-oracle, none"),
        ("run:\n  preset: big\n", r"run\.preset: 'big' is not one of"),
        ("run:\n  stereo: 1\n", r"run\.stereo: expected true or false"),
    ],
)
def test_a_value_the_field_refuses_is_an_error_at_load(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(MdvioError, match=match):
        load_config(path)


def test_vio_config_and_vio_run_refuse_the_same_value_before_any_output(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("run:\n  backend_lag_frames: -1\n")
    out = tmp_path / "out"
    for argv in (
        ["config", "--config", str(path)],
        ["run", "--sequence", str(tmp_path), "--out", str(out), "--config", str(path)],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "run.backend_lag_frames: must be >= 0" in err
    assert not out.exists()


def test_a_config_that_is_not_utf8_is_a_one_line_error(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes("frontend:\n  fast_threshold: 12  # r\xe9glage\n".encode("latin-1"))
    with pytest.raises(InputError, match="not UTF-8"):
        load_config(path)


def test_assigning_a_refused_value_in_code_fails_as_a_yaml_value_would():
    config = load_config()
    with pytest.raises(InvalidValueError, match="max_frames: must be > 0"):
        config.run.max_frames = 0
    with pytest.raises(InvalidValueError, match="lag_s: must be a finite number"):
        dataclasses.replace(config.backend.window, lag_s=float("inf"))
    config.frontend.drop_moving_at = None  # an optional bound may be switched off
    assert config.frontend.drop_rule is not None


def test_show_prints_each_fields_unit_and_allowed_values():
    text = config_to_yaml(load_config())
    assert re.search(r"^    lag_s: 2\.5  # fixed-lag smoother window \[s\] \(> 0\)$", text, re.MULTILINE)
    assert re.search(r"^  descriptor: mdnet  # .*mdnet \| orb \| freak \| none$", text, re.MULTILINE)

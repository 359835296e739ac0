"""The built-in configuration: printable as YAML, overridable by a file, strict about unknown keys."""

import dataclasses
import re

import pytest
import yaml

from mdvio.errors import InputError, InvalidValueError, MdvioError
from mdvio.vio.cli import main
from mdvio.vio.config import MOVED_KEYS, PipelineConfig, apply_overrides, config_to_yaml, load_config


def test_show_round_trips_through_yaml(tmp_path):
    text = config_to_yaml(load_config())
    shown = yaml.safe_load(text)
    assert set(shown) == {"run", "frontend", "backend"}
    path = tmp_path / "same.yaml"
    path.write_text(text)
    assert load_config(path) == load_config()


def test_override_changes_only_named_keys(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("frontend:\n  detection:\n    fast_threshold: 12\nbackend:\n  window:\n    lag_s: 4\n")
    config, default = load_config(path), load_config()
    assert config.frontend.detection.fast_threshold == 12 and config.backend.window.lag_s == 4.0
    assert isinstance(config.backend.window.lag_s, float)
    assert config.frontend.detection.max_features == default.frontend.detection.max_features


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("frontend:\n  no_such_knob: 1\n", "unknown key 'no_such_knob'"),
        ("nope:\n  a: 1\n", "unknown section 'nope'"),
        ("frontend:\n  detection: {fast_threshold: fast}\n", "expected a number"),
        ("frontend: [1, 2]\n", "must be a mapping"),
        ("frontend: {detection: {fast_threshold: 1}\n", "not valid YAML"),
        ("frontend:\n  detection: {no_such_knob: 1}\n", r"frontend\.detection: unknown key 'no_such_knob'"),
        ("frontend:\n  detection: 5\n", "section 'detection' must be a mapping"),
        # an old flat key read into a section the file gives as something else than a mapping
        ("frontend:\n  detection: 5\n  fast_threshold: 25\n", "frontend.detection: section 'detection' must be"),
        # an old key and its new name in one file: which one is meant is not for the loader to guess
        (
            "run: {classifier: oracle}\nfrontend: {classification: {classifier: none}}\n",
            "run.classifier is the old name of frontend.classification.classifier, and both are given",
        ),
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
    assert re.search(r"^  detection:  # \S", out, re.MULTILINE)
    assert re.search(r"^    fast_threshold: \d+  # \S", out, re.MULTILINE)
    assert re.search(r"^    classifier: mdnet  # \S", out, re.MULTILINE)
    assert re.search(r"^  window:  # \S", out, re.MULTILINE)
    assert re.search(r"^    lag_s: [\d.]+  # \S", out, re.MULTILINE)
    assert "focal_px" not in out  # calibration, not a tunable


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("backend:\n  window: {lag_s: 1.0}\n", r"backend\.moving_start\.init_window_s .* must be shorter"),
        ("backend:\n  window: {lag_s: .nan}\n", r"backend\.window\.lag_s: must be a finite number"),
        ("backend:\n  vision: {pixel_sigma_px: -1}\n", r"backend\.vision\.pixel_sigma_px: must be > 0"),
        (
            "frontend:\n  verification: {descriptor: 5}\n",
            r"frontend\.verification\.descriptor: 5 is not one of mdnet, orb, freak, none",
        ),
        (
            "frontend:\n  verification: {verify_reference: middle}\n",
            r"frontend\.verification\.verify_reference: 'middle' is not one of",
        ),
        ("frontend:\n  filter: {drop_moving_at: .nan}\n", r"frontend\.filter\.drop_moving_at: must be a finite number"),
        ("frontend:\n  filter: {drop_unstable_at: 1.5}\n", r"frontend\.filter\.drop_unstable_at: must be <= 1"),
        (
            "frontend:\n  detection: {fast_threshold: 12.5}\n",
            r"frontend\.detection\.fast_threshold: expected a whole number",
        ),
        # an old flat key's value is checked where it is read into
        ("frontend:\n  fast_threshold: 12.5\n", r"frontend\.detection\.fast_threshold: expected a whole number"),
        ("run:\n  max_frames: ten\n", r"run\.max_frames: expected a number, got 'ten'"),
        ("run:\n  max_frames: 0\n", r"run\.max_frames: must be > 0"),
        ("run:\n  backend_lag_frames: -1\n", r"run\.backend_lag_frames: must be >= 0"),
        (
            "frontend:\n  classification: {classifier: foo}\n",
            r"frontend\.classification\.classifier: 'foo' is not one of mdnet, oracle, motion-oracle, none",
        ),
        ("frontend:\n  classification: {preset: big}\n", r"frontend\.classification\.preset: 'big' is not one of"),
        ("run:\n  preset: big\n", r"frontend\.classification\.preset: 'big' is not one of"),
        (
            "frontend:\n  classification: {input_scale: 3}\n",
            r"frontend\.classification\.input_scale: must be <= 2",
        ),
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
    config.frontend.filter.drop_moving_at = None  # an optional bound may be switched off
    assert config.frontend.filter.drop_rule is not None
    # a field that moved into a section, set where it was, would change nothing: refused, naming where it is
    with pytest.raises(AttributeError, match="FrontendConfig has no field 'fast_threshold': it is detection"):
        config.frontend.fast_threshold = 25
    with pytest.raises(AttributeError, match="RunConfig has no field 'classifier'"):
        config.run.classifier = "oracle"


def test_show_prints_each_fields_unit_and_allowed_values():
    text = config_to_yaml(load_config())
    assert re.search(r"^    lag_s: 2\.5  # fixed-lag smoother window \[s\] \(> 0\)$", text, re.MULTILINE)
    assert re.search(r"^    descriptor: mdnet  # .*mdnet \| orb \| freak \| none$", text, re.MULTILINE)


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == "mdvio.vio.config" and r.levelname == "WARNING"]


def test_an_old_flat_frontend_key_is_read_into_its_section_with_one_warning(tmp_path, caplog):
    path = tmp_path / "old.yaml"
    path.write_text("frontend:\n  fast_threshold: 25\n  descriptor: orb\n")
    with caplog.at_level("WARNING", logger="mdvio.vio.config"):
        config = load_config(path)
    assert config.frontend.detection.fast_threshold == 25 and config.frontend.verification.descriptor == "orb"
    assert config.frontend.detection.max_features == load_config().frontend.detection.max_features
    said = _warnings(caplog)
    assert said == [
        f"{path}: old key frontend.fast_threshold read as frontend.detection.fast_threshold "
        "(write that instead to silence this warning)",
        f"{path}: old key frontend.descriptor read as frontend.verification.descriptor "
        "(write that instead to silence this warning)",
    ]


def test_the_old_run_classifier_keys_are_read_into_frontend_classification(tmp_path, caplog):
    path = tmp_path / "old.yaml"
    path.write_text(
        "run:\n  classifier: oracle\n  weights: my.pt\n  preset: cpu\n  mdnet_input_scale: 0.75\n  max_frames: 9\n"
    )
    with caplog.at_level("WARNING", logger="mdvio.vio.config"):
        config = load_config(path)
    c = config.frontend.classification
    assert (c.classifier, c.weights, c.preset, c.input_scale) == ("oracle", "my.pt", "cpu", 0.75)
    assert config.run.max_frames == 9  # a key still in `run` stays there, and is not warned about
    said = _warnings(caplog)
    assert len(said) == 4 and all(s.count("\n") == 0 for s in said)
    assert f"{path}: old key run.mdnet_input_scale read as frontend.classification.input_scale" in said[3]
    for key in ("classifier", "weights", "preset"):
        assert any(f"old key run.{key} read as frontend.classification.{key} " in s for s in said)


def test_a_sectioned_frontend_key_loads_without_a_warning(tmp_path, caplog):
    path = tmp_path / "new.yaml"
    path.write_text(
        "frontend:\n  detection: {fast_threshold: 25}\n  classification: {classifier: oracle, input_scale: 0.5}\n"
        "  filter: {motion_evidence: true}\n"
    )
    with caplog.at_level("WARNING", logger="mdvio.vio.config"):
        config = load_config(path)
    assert config.frontend.detection.fast_threshold == 25
    assert config.frontend.classification.classifier == "oracle" and config.frontend.classification.input_scale == 0.5
    assert config.frontend.filter.belief_decides
    assert _warnings(caplog) == []


def test_dotted_overrides_take_old_and_new_keys_alike(caplog):
    # what `--set KEY=VALUE` (bench/belief_track_kinds.py) builds from `frontend.fast_threshold=25`
    with caplog.at_level("WARNING", logger="mdvio.vio.config"):
        old = apply_overrides(PipelineConfig(), {"frontend": {"fast_threshold": 25}}, "--set")
    new = apply_overrides(PipelineConfig(), {"frontend": {"detection": {"fast_threshold": 25}}}, "--set")
    assert old == new and old.frontend.detection.fast_threshold == 25
    assert _warnings(caplog) == [
        "--set: old key frontend.fast_threshold read as frontend.detection.fast_threshold "
        "(write that instead to silence this warning)"
    ]


def test_every_old_key_names_a_field_and_every_old_frontend_field_has_its_old_key():
    config = PipelineConfig()
    for old, new in MOVED_KEYS.items():
        *sections, key = new.split(".")
        node = config
        for name in sections:
            node = getattr(node, name)
        assert key in {f.name for f in dataclasses.fields(node)}, old
    moved_from_run = {"classifier", "weights", "preset", "input_scale"}
    # fields added after the frontend had sections: no file ever spelt them flat
    newer = {"runtime", "verdict_latency_frames"}
    for section in dataclasses.fields(config.frontend):
        for f in dataclasses.fields(getattr(config.frontend, section.name)):
            if f.name not in moved_from_run | newer:
                assert MOVED_KEYS[f"frontend.{f.name}"] == f"frontend.{section.name}.{f.name}"


def test_an_unknown_frontend_key_is_still_a_one_line_error(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("frontend:\n  no_such_knob: 1\n")
    assert main(["config", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{path}: frontend: unknown key 'no_such_knob'" in err


def test_vio_config_shows_an_old_file_in_the_new_layout(tmp_path, capsys, caplog):
    path = tmp_path / "old.yaml"
    path.write_text("run:\n  classifier: none\nfrontend:\n  klt_win_px: 31\n")
    with caplog.at_level("WARNING", logger="mdvio.vio.config"):  # the CLI prints each on a line of stderr
        assert main(["config", "--config", str(path)]) == 0
    shown = yaml.safe_load(capsys.readouterr().out)
    assert "classifier" not in shown["run"] and "klt_win_px" not in shown["frontend"]
    assert shown["frontend"]["classification"]["classifier"] == "none"
    assert shown["frontend"]["tracking"]["klt_win_px"] == 31
    said = _warnings(caplog)
    assert len(said) == 2 and "frontend.classification.classifier" in said[0] and "tracking.klt_win_px" in said[1]


def test_vio_run_flags_set_the_frontend_sections_and_override_the_file(tmp_path):
    from mdvio.vio.cli import build_parser
    from mdvio.vio.commands import run as run_command

    path = tmp_path / "c.yaml"
    path.write_text("frontend:\n  classification: {classifier: none, preset: cpu}\n")
    flags = ["--classifier", "oracle", "--weights", "w.pt", "--descriptor", "orb", "--motion-filter", "off"]
    argv = ["run", "--sequence", "s", "--out", "o", "--config", str(path), *flags, "--max-frames", "7"]
    config = run_command._config(build_parser().parse_args(argv))
    c = config.frontend.classification
    assert (c.classifier, c.weights, c.preset) == ("oracle", "w.pt", "cpu")
    assert config.frontend.verification.descriptor == "orb" and not config.frontend.filter.motion_filter
    assert config.run.max_frames == 7

"""The one built-in pipeline configuration: frontend + backend + run tunables, printable and overridable by YAML.

`vio config --show` prints it as YAML with each tunable's meaning and unit (field metadata: `mdvio.tunables`);
`vio run --config FILE` overrides any subset of it, nested as printed (the backend's tunables
by section: `backend: {imu: {imu_noise_scale: 4.0}}`). Unknown keys are user errors, and so is a backend key of the
old flat layout (it names its section), which would otherwise change nothing. Values are checked once, when
the sections are built: a type, a bound or a mode the field refuses is an error naming the file and the key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from mdvio.backend.config import BackendConfig
from mdvio.errors import InputError, InvalidValueError
from mdvio.frontend.config import ClassifierName, FrontendConfig
from mdvio.frontend.mdnet_presets import DEFAULT_PRESET, PRESETS
from mdvio.text_files import read_text
from mdvio.tunables import Tunables, describe, section, tunable


@dataclass
class RunConfig(Tunables):
    """Tunables of the `vio run` pipeline itself."""

    classifier: ClassifierName = tunable(
        "mdnet", "corner classifier: mdnet | oracle (synthetic label images) | motion-oracle (their motion) | none"
    )
    weights: str | None = tunable(None, "MD-Net weights file; null: the packaged default")
    preset: str = tunable(
        DEFAULT_PRESET, f"MD-Net preset of the packaged weights: {' | '.join(PRESETS)}", choices=tuple(PRESETS)
    )
    mdnet_input_scale: float | None = tunable(
        None, "image scale MD-Net runs at; null: its weights' own", ge=0.1, le=2.0
    )
    stereo: bool = tunable(False, "also track into cam1 (EuRoC stereo): the right rays give tracks their depth")
    max_frames: int | None = tunable(None, "stop after this many camera frames; null: the whole sequence", gt=0)
    progress: bool = tunable(True, "show a progress bar on stderr")
    backend_process: bool = tunable(
        True, "run the backend in a child process, overlapping the frontend (same results as inline)"
    )
    backend_lag_frames: int = tunable(
        3, "the backend may run this many frames behind the frontend (evens out the stalls)"
    )


@dataclass
class PipelineConfig(Tunables):
    """Everything `vio run` can be told, in three sections."""

    run: RunConfig = section(RunConfig, "the run itself")
    frontend: FrontendConfig = section(FrontendConfig, "corners, classification, tracking, verification")
    backend: BackendConfig = section(BackendConfig, "the sliding-window estimator")


def _section_yaml(section: Any, indent: str) -> list[str]:
    """One line per field, `indent` deep, with its documentation and unit; a sub-section nests its fields."""
    lines = []
    for f in dataclasses.fields(section):
        current = getattr(section, f.name)
        text = describe(type(section), f)
        comment = f"  # {text}" if text else ""
        if dataclasses.is_dataclass(current):
            lines += [f"{indent}{f.name}:{comment}", *_section_yaml(current, indent + "  ")]
            continue
        value = yaml.safe_dump(current, default_flow_style=True).strip()
        value = value.removesuffix("...").strip()
        lines.append(f"{indent}{f.name}: {value}{comment}")
    return lines


def config_to_yaml(config: PipelineConfig) -> str:
    """The configuration as commented YAML (what `vio config --show` prints)."""
    lines = ["# mdvio pipeline configuration; any subset of these keys may be given to `vio run --config FILE`"]
    for f in dataclasses.fields(config):
        lines += [f"{f.name}:", *_section_yaml(getattr(config, f.name), "  ")]
    return "\n".join(lines) + "\n"


def _moved_to(section: Any, key: str) -> str | None:
    """The sub-section of `section` that has a field `key` (an old flat backend key), or None."""
    for f in dataclasses.fields(section):
        sub = getattr(section, f.name)
        if dataclasses.is_dataclass(sub) and key in {g.name for g in dataclasses.fields(sub)}:
            return f.name
    return None


def _apply(section: Any, values: dict, where: str) -> Any:
    """A copy of `section` with `values` set, built anew so that its `__post_init__` checks every value."""
    known = {f.name: f for f in dataclasses.fields(section)}
    changes = {}
    for key, value in values.items():
        if key not in known:
            moved = _moved_to(section, key)
            if moved is not None:
                raise InputError(
                    f"{where}: key {key!r} moved to section {moved!r}: write it as {moved}: {{{key}: ...}}"
                )
            raise InputError(f"{where}: unknown key {key!r}; known keys: {', '.join(known)}")
        current = getattr(section, key)
        if dataclasses.is_dataclass(current):
            if not isinstance(value, dict):
                raise InputError(f"{where}.{key}: section {key!r} must be a mapping")
            value = _apply(current, value, f"{where}.{key}")
        elif isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)  # YAML's `4` for a float field
        changes[key] = value
    try:
        return dataclasses.replace(section, **changes)
    except InvalidValueError as err:  # its message starts with the field's name
        raise InvalidValueError(f"{where}.{err}") from None


def apply_overrides(config: PipelineConfig, overrides: dict, source: str = "config") -> PipelineConfig:
    """Set the keys of `overrides` (`{"frontend": {"fast_threshold": 15}, "backend": {"window": {"lag_s": 4}}}`)
    on `config` in place (each section it names is replaced by a validated copy)."""
    if not isinstance(overrides, dict):
        raise InputError(f"{source}: expected a mapping of sections (run, frontend, backend)")
    sections = {f.name for f in dataclasses.fields(config)}
    for name, values in overrides.items():
        if name not in sections:
            raise InputError(f"{source}: unknown section {name!r}; sections: {', '.join(sorted(sections))}")
        if not isinstance(values, dict):
            raise InputError(f"{source}: section {name!r} must be a mapping")
        setattr(config, name, _apply(getattr(config, name), values, f"{source}: {name}"))
    return config


def load_config(path: str | Path | None = None) -> PipelineConfig:
    """The built-in default, overridden by the YAML file at `path` when given."""
    config = PipelineConfig()
    if path is None:
        return config
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: config file not found")
    text = read_text(path, "config file")
    try:
        overrides = yaml.safe_load(text) or {}
    except yaml.YAMLError as err:
        raise InputError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
    return apply_overrides(config, overrides, str(path))

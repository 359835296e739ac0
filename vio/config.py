"""The one built-in pipeline configuration: frontend + backend + run tunables, printable and overridable by YAML.

`vio config --show` prints it as YAML with each tunable's comment (its meaning and unit, taken from the
dataclass source); `vio run --config FILE` overrides any subset of it, nested as printed (the backend's tunables
by section: `backend: {imu: {imu_noise_scale: 4.0}}`). Unknown keys are user errors, and so is a backend key of the
old flat layout (it names its section), which would otherwise change nothing.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from mdvio.backend.config import BackendConfig
from mdvio.errors import InputError, InvalidValueError
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.mdnet import DEFAULT_PRESET


@dataclass
class RunConfig:
    """Tunables of the `vio run` pipeline itself."""

    classifier: str = "mdnet"  # mdnet | oracle (synthetic label images) | none
    weights: str | None = None  # MD-Net weights file; None = the packaged default
    preset: str = DEFAULT_PRESET  # MD-Net preset of the packaged weights: cpu-street | cpu-hires | cpu | cpu-fine
    mdnet_input_scale: float | None = None  # image scale MD-Net runs at; None = its weights' own
    stereo: bool = False  # also track into cam1 (EuRoC stereo): the right rays give tracks their depth
    max_frames: int | None = None  # stop after this many camera frames; None = whole sequence
    progress: bool = True  # show a progress bar on stderr
    backend_process: bool = True  # backend in a child process, overlapping the frontend (same results as inline)
    backend_lag_frames: int = 3  # the backend may run this many frames behind the frontend (evens out the stalls)


@dataclass
class PipelineConfig:
    """Everything `vio run` can be told, in three sections."""

    run: RunConfig = field(default_factory=RunConfig)
    frontend: FrontendConfig = field(default_factory=FrontendConfig)
    backend: BackendConfig = field(default_factory=BackendConfig)


def _field_comments(cls: type) -> dict[str, str]:
    """Trailing `# comment` of each field in the dataclass source (the tunable's meaning and unit)."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    pattern = re.compile(r"^\s+(\w+)\s*:[^=#]*=[^#]*#\s*(.+)$")
    return {m.group(1): m.group(2).strip() for m in map(pattern.match, source.splitlines()) if m}


def _section_yaml(section: Any, indent: str) -> list[str]:
    """One line per field, `indent` deep; a field that is itself a section (the backend's) nests its fields."""
    comments = _field_comments(type(section))
    lines = []
    for f in dataclasses.fields(section):
        current = getattr(section, f.name)
        comment = f"  # {comments[f.name]}" if f.name in comments else ""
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
    """A copy of `section` with `values` set (type-checked); built anew, so its `__post_init__` validates it."""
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
        elif isinstance(current, bool) and not isinstance(value, bool):
            raise InputError(f"{where}.{key}: expected true or false, got {value!r}")
        elif isinstance(current, (int, float)) and not isinstance(current, bool):
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise InputError(f"{where}.{key}: expected a number, got {value!r}")
            value = float(value) if isinstance(current, float) else value
        changes[key] = value
    try:
        return dataclasses.replace(section, **changes)
    except InvalidValueError as err:
        raise InvalidValueError(f"{where}: {err}") from None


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
    try:
        overrides = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise InputError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
    return apply_overrides(config, overrides, str(path))

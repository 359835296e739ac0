"""The one built-in pipeline configuration: frontend + backend + run tunables, printable and overridable by YAML.

`vio config --show` prints it as YAML with each tunable's comment (its meaning and unit, taken from the
dataclass source); `vio run --config FILE` overrides any subset of it. Unknown keys are user errors.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from mdvio.backend.config import BackendConfig
from mdvio.errors import InputError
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


_Section = RunConfig | FrontendConfig | BackendConfig


def _field_comments(cls: type) -> dict[str, str]:
    """Trailing `# comment` of each field in the dataclass source (the tunable's meaning and unit)."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    pattern = re.compile(r"^\s+(\w+)\s*:[^=#]*=[^#]*#\s*(.+)$")
    return {m.group(1): m.group(2).strip() for m in map(pattern.match, source.splitlines()) if m}


def _section_yaml(name: str, section: _Section) -> list[str]:
    comments = _field_comments(type(section))
    lines = [f"{name}:"]
    for f in dataclasses.fields(section):
        value = yaml.safe_dump(getattr(section, f.name), default_flow_style=True).strip()
        value = value.removesuffix("...").strip()
        comment = f"  # {comments[f.name]}" if f.name in comments else ""
        lines.append(f"  {f.name}: {value}{comment}")
    return lines


def config_to_yaml(config: PipelineConfig) -> str:
    """The configuration as commented YAML (what `vio config --show` prints)."""
    lines = ["# mdvio pipeline configuration; any subset of these keys may be given to `vio run --config FILE`"]
    for f in dataclasses.fields(config):
        lines += _section_yaml(f.name, getattr(config, f.name))
    return "\n".join(lines) + "\n"


def _apply(section: _Section, values: dict, where: str) -> None:
    known = {f.name: f for f in dataclasses.fields(section)}
    for key, value in values.items():
        if key not in known:
            raise InputError(f"{where}: unknown key {key!r}; known keys: {', '.join(known)}")
        current = getattr(section, key)
        if isinstance(current, bool) and not isinstance(value, bool):
            raise InputError(f"{where}.{key}: expected true or false, got {value!r}")
        if isinstance(current, (int, float)) and not isinstance(current, bool):
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise InputError(f"{where}.{key}: expected a number, got {value!r}")
            value = float(value) if isinstance(current, float) else value
        setattr(section, key, value)


def apply_overrides(config: PipelineConfig, overrides: dict, source: str = "config") -> PipelineConfig:
    """Set the keys of `overrides` (`{"frontend": {"fast_threshold": 15}, ...}`) on `config` in place."""
    if not isinstance(overrides, dict):
        raise InputError(f"{source}: expected a mapping of sections (run, frontend, backend)")
    sections = {f.name for f in dataclasses.fields(config)}
    for name, values in overrides.items():
        if name not in sections:
            raise InputError(f"{source}: unknown section {name!r}; sections: {', '.join(sorted(sections))}")
        if not isinstance(values, dict):
            raise InputError(f"{source}: section {name!r} must be a mapping")
        _apply(getattr(config, name), values, f"{source}: {name}")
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

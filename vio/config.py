"""The one built-in pipeline configuration: frontend + backend + run tunables, printable and overridable by YAML.

`vio config --show` prints it as YAML with each tunable's meaning and unit (field metadata: `mdvio.tunables`);
`vio run --config FILE` overrides any subset of it, nested as printed (the frontend's and the backend's tunables
by section: `frontend: {detection: {fast_threshold: 25}}`, `backend: {imu: {imu_noise_scale: 4.0}}`). Unknown keys
are user errors, and so is a backend key of the old flat layout (it names its section), which would otherwise
change nothing. A key of the frontend's old flat layout, or a classifier setting of the old `run` section
(`MOVED_KEYS`), is still read, into its new place, with one warning line naming the new key. Values are checked
once, when the sections are built: a type, a bound or a mode the field refuses is an error naming the file and
the key.
"""

from __future__ import annotations

import copy
import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from mdvio.backend.config import BackendConfig
from mdvio.errors import InputError, InvalidValueError
from mdvio.frontend.config import FrontendConfig
from mdvio.text_files import read_text
from mdvio.tunables import Tunables, describe, section, tunable

log = logging.getLogger(__name__)


@dataclass
class RunConfig(Tunables):
    """Tunables of the `vio run` pipeline itself."""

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
    frontend: FrontendConfig = section(FrontendConfig, "corners, tracking, classifier, motion filter, verification")
    backend: BackendConfig = section(BackendConfig, "the sliding-window estimator")


# The frontend's flat keys before its sections, by the section each went to (the field kept its name)
_FLAT_FRONTEND_KEYS: dict[str, tuple[str, ...]] = {
    "detection": (
        "fast_threshold",
        "max_features",
        "grid_rows",
        "grid_cols",
        "min_distance_px",
        "border_px",
        "redetect_ratio",
        "detect_interval_frames",
        "starved_ratio",
    ),
    "tracking": ("klt_win_px", "klt_levels", "fb_max_px"),
    "stereo": ("stereo_win_px", "stereo_max_epipolar_px", "stereo_fb_max_px"),
    "ransac": ("ransac_threshold_px", "ransac_confidence", "use_rotation_prior"),
    "classification": ("classify_every_n", "prob_smoothing"),
    "filter": ("motion_filter", "drop_unstable_at", "drop_moving_at", "motion_evidence"),
    "verification": ("descriptor", "verify_reference", "descriptor_max_distance"),
    "inference": ("torch_threads",),
}
# Old key -> new key, dotted from the top of a config file: what a file written before the frontend's sections
# (when the classifier's settings were the run's) said still means what it meant. Frozen: a key that moves
# later is added, none is taken out.
MOVED_KEYS: dict[str, str] = {
    "run.classifier": "frontend.classification.classifier",
    "run.weights": "frontend.classification.weights",
    "run.preset": "frontend.classification.preset",
    "run.mdnet_input_scale": "frontend.classification.input_scale",
    **{f"frontend.{key}": f"frontend.{name}.{key}" for name, keys in _FLAT_FRONTEND_KEYS.items() for key in keys},
}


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


def _with_moved_keys(overrides: dict, source: str) -> dict:
    """A copy of `overrides` with each key of an old layout (`MOVED_KEYS`) at its new place, each said in one
    warning line; InputError for a key given under both its old and its new name."""
    overrides = copy.deepcopy(overrides)
    for old, new in MOVED_KEYS.items():
        *old_sections, old_key = old.split(".")
        node: Any = overrides
        for name in old_sections:
            node = node.get(name) if isinstance(node, dict) else None
        if not isinstance(node, dict) or old_key not in node:
            continue
        value = node.pop(old_key)
        *new_sections, new_key = new.split(".")
        node = overrides
        for depth, name in enumerate(new_sections):
            node = node.setdefault(name, {})
            if not isinstance(node, dict):
                raise InputError(f"{source}: {'.'.join(new_sections[: depth + 1])}: section {name!r} must be a mapping")
        if new_key in node:
            raise InputError(f"{source}: {old} is the old name of {new}, and both are given: keep {new}")
        node[new_key] = value
        log.warning("%s: old key %s read as %s (write that instead to silence this warning)", source, old, new)
    return overrides


def apply_overrides(config: PipelineConfig, overrides: dict, source: str = "config") -> PipelineConfig:
    """Set the keys of `overrides` (`{"frontend": {"detection": {"fast_threshold": 15}}, "backend": {"window":
    {"lag_s": 4}}}`) on `config` in place (each section it names is replaced by a validated copy); a key of an old
    layout (`MOVED_KEYS`) is read into its new place, with a warning."""
    if not isinstance(overrides, dict):
        raise InputError(f"{source}: expected a mapping of sections (run, frontend, backend)")
    overrides = _with_moved_keys(overrides, source)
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

"""Frontend variants of a run (`mdnet-on`, `orb-off`, ...): the descriptor verifying tracks and the motion filter
switch, as `vio ablate` and `vio batch` name them."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import cast

from mdvio.errors import InputError
from mdvio.frontend.config import Descriptor
from mdvio.vio.config import PipelineConfig


@dataclass(frozen=True)
class Variant:
    """One variant: a display name, the frontend switches it sets, and its key (`orb-on`, a folder name)."""

    name: str
    motion_filter: bool
    descriptor: Descriptor
    key: str = ""


DESCRIPTORS = ("mdnet", "orb", "freak")
DEFAULT_VARIANTS = ("mdnet-on", "mdnet-off", "orb-on", "freak-on")


def parse_variant(key: str) -> Variant:
    """`<descriptor>-<on|off>` (e.g. `orb-off`) -> the Variant; InputError for anything else."""
    descriptor, _, switch = key.partition("-")
    if descriptor not in DESCRIPTORS or switch not in ("on", "off"):
        raise InputError(f"variant {key!r}: expected <descriptor>-<on|off> with descriptor in {', '.join(DESCRIPTORS)}")
    return Variant(f"{descriptor}, filter {switch}", switch == "on", cast(Descriptor, descriptor), key)


def parse_variants(text: str | None, default: tuple[str, ...] = DEFAULT_VARIANTS) -> tuple[Variant, ...]:
    """A comma-separated list of variant keys (None: `default`); InputError for an unknown or repeated one."""
    keys = [k.strip() for k in text.split(",") if k.strip()] if text else list(default)
    if not keys:
        raise InputError("no variant given")
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise InputError(f"variant {repeated[0]!r} is given twice")
    return tuple(parse_variant(k) for k in keys)


def variant_config(base: PipelineConfig, variant: Variant) -> PipelineConfig:
    """A copy of `base` with the variant's frontend switches set."""
    config = copy.deepcopy(base)
    config.frontend.motion_filter = variant.motion_filter
    config.frontend.descriptor = variant.descriptor
    return config

"""Frontend variants of a run (`mdnet-on`, `orb-off`, ...): the descriptor verifying tracks and the motion filter
switch, as `vio ablate` and `vio batch` name them."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import cast

from mdvio.errors import InputError
from mdvio.frontend.config import DESCRIPTORS as FRONTEND_DESCRIPTORS
from mdvio.frontend.config import ClassifierName, Descriptor
from mdvio.vio.config import PipelineConfig


@dataclass(frozen=True)
class Variant:
    """One variant: a display name, the frontend switches it sets, and its key (`orb-on`, a folder name).

    `motion_evidence` None and `classifier` None keep the base configuration's."""

    name: str
    motion_filter: bool
    descriptor: Descriptor
    key: str = ""
    motion_evidence: bool | None = None
    classifier: ClassifierName | None = None


# every descriptor a frontend can verify tracks with (a variant names one)
DESCRIPTORS = tuple(d for d in FRONTEND_DESCRIPTORS if d != "none")
# How a variant judges motion (`<descriptor>-<judge>`): `on` as configured, `off` not at all, and the motion
# belief's ablation (backend/motion_belief.py): MD-Net's looks alone, geometry alone (no classifier), both, and
# the synthetic streets' motion truth as the classifier (`moving_now` labels).
JUDGES: dict[str, tuple[str, bool, bool | None, ClassifierName | None]] = {
    "on": ("filter on", True, None, None),
    "off": ("filter off", False, None, None),
    "looks": ("appearance only", True, False, None),
    "geometry": ("geometry only", True, True, "none"),
    "both": ("appearance + geometry", True, True, None),
    "oracle": ("true motion", True, False, "motion-oracle"),
}
DEFAULT_VARIANTS = ("mdnet-on", "mdnet-off", "orb-on", "freak-on")
MOTION_VARIANTS = ("mdnet-off", "mdnet-looks", "mdnet-geometry", "mdnet-both", "mdnet-oracle")


def parse_variant(key: str) -> Variant:
    """`<descriptor>-<judge>` (e.g. `orb-off`, `mdnet-both`) -> the Variant; InputError for anything else."""
    descriptor, _, judge = key.partition("-")
    if descriptor not in DESCRIPTORS or judge not in JUDGES:
        raise InputError(
            f"variant {key!r}: expected <descriptor>-<{'|'.join(JUDGES)}> with descriptor in {', '.join(DESCRIPTORS)}"
        )
    label, motion_filter, evidence, classifier = JUDGES[judge]
    return Variant(f"{descriptor}, {label}", motion_filter, cast(Descriptor, descriptor), key, evidence, classifier)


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
    config.frontend.filter.motion_filter = variant.motion_filter
    config.frontend.verification.descriptor = variant.descriptor
    if variant.motion_evidence is not None:
        config.frontend.filter.motion_evidence = variant.motion_evidence
    if variant.classifier is not None:
        config.frontend.classification.classifier = variant.classifier
    return config

"""The motion filter: keep a corner only if it is classified static, and count what was dropped per class.

Two decision rules: the paper's argmax, and per-class drop thresholds (`DropRule`). MD-Net trained on streets
is unsure on scenes unlike them (an indoor room: bright walls read as sky, boxes as cars), and the two errors
cost differently: a kept moving corner drags the pose, a kept tree corner is static over a window's seconds.
`bench/filter_rule_sweep.py` picks the thresholds on one half of CamVid val and scores the other half and EuRoC.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mdvio.classes import CLASS_NAMES, MOVING, STATIC, UNSTABLE


@dataclass
class FilterCounts:
    """Corners seen and dropped by the filter, per predicted class (argmax); `uncertain` = tied probabilities."""

    seen: int = 0
    dropped: dict[str, int] = field(default_factory=lambda: {"unstable": 0, "moving": 0, "static": 0, "uncertain": 0})

    def add(self, other: FilterCounts) -> None:
        """Accumulate another count into this one."""
        self.seen += other.seen
        for k, v in other.dropped.items():
            self.dropped[k] += v


def predicted_class(class_probs: np.ndarray) -> np.ndarray:
    """`(N, 3) -> (N,)` argmax class id, or -1 where the top two probabilities tie (e.g. void in the oracle)."""
    if len(class_probs) == 0:
        return np.zeros(0, int)
    top2 = np.sort(class_probs, axis=1)[:, -2:]
    cls = np.argmax(class_probs, axis=1)
    cls[np.isclose(top2[:, 1], top2[:, 0])] = -1
    return cls


@dataclass(frozen=True)
class DropRule:
    """Drop a corner when `P(unstable) >= unstable_at` or `P(moving) >= moving_at` (a bound above 1 never drops)."""

    unstable_at: float
    moving_at: float

    def drops(self, class_probs: np.ndarray) -> np.ndarray:
        """`(N, 3) -> (N,)` bool: the corners this rule drops."""
        return (class_probs[:, UNSTABLE] >= self.unstable_at) | (class_probs[:, MOVING] >= self.moving_at)


def static_mask(class_probs: np.ndarray, rule: DropRule | None = None) -> np.ndarray:
    """`(N, 3) -> (N,)` bool: the corners kept as static, by argmax (`rule` None) or by the drop thresholds."""
    if rule is None:
        return predicted_class(class_probs) == STATIC
    return ~rule.drops(class_probs)


def dropped_class(class_probs: np.ndarray, rule: DropRule | None = None) -> np.ndarray:
    """`(N, 3) -> (N,)` the class a dropped corner is counted under: the one whose bound it reached (moving
    first), or its argmax under the argmax rule (-1 for ties)."""
    if rule is None:
        return predicted_class(class_probs)
    return np.where(class_probs[:, MOVING] >= rule.moving_at, MOVING, UNSTABLE)


def decided_class(class_probs: np.ndarray, rule: DropRule | None = None) -> np.ndarray:
    """`(N, 3) -> (N,)` the filter's verdict as a class id: static where kept, else the class it was dropped as
    (under the argmax rule: the argmax, ties to the lowest id)."""
    if rule is None:
        return np.argmax(class_probs, axis=1)
    return np.where(static_mask(class_probs, rule), STATIC, dropped_class(class_probs, rule))


def apply_motion_filter(
    class_probs: np.ndarray, enabled: bool = True, rule: DropRule | None = None
) -> tuple[np.ndarray, FilterCounts]:
    """Which corners to keep, and the per-class counts of the dropped ones.

    Args:
        class_probs: `(N, 3)` P(unstable, moving, static).
        enabled: False keeps every corner (the ablation's "filter off"); counts then show zero drops.
        rule: None for the argmax rule, else the per-class drop thresholds.

    Returns:
        `(N,)` bool keep mask, and the counts.
    """
    counts = FilterCounts(seen=len(class_probs))
    if not enabled:
        return np.ones(len(class_probs), bool), counts
    keep = static_mask(class_probs, rule)
    cls = dropped_class(class_probs[~keep], rule)
    for cid, name in enumerate(CLASS_NAMES):
        counts.dropped[name] = int(np.sum(cls == cid))
    counts.dropped["uncertain"] = int(np.sum(cls == -1))
    return keep, counts

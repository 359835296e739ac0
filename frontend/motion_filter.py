"""The motion filter: keep a corner only if it is classified static, and count what was dropped per class."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

CLASS_NAMES = ("unstable", "moving", "static")  # index = class id
STATIC = 2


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


def static_mask(class_probs: np.ndarray, static_threshold: float | None = None) -> np.ndarray:
    """`(N, 3) -> (N,)` bool: static by argmax, or by `P(static) >= static_threshold` when one is given."""
    if static_threshold is None:
        return predicted_class(class_probs) == STATIC
    return class_probs[:, STATIC] >= static_threshold


def apply_motion_filter(
    class_probs: np.ndarray, enabled: bool = True, static_threshold: float | None = None
) -> tuple[np.ndarray, FilterCounts]:
    """Which corners to keep, and the per-class counts of the dropped ones.

    Args:
        class_probs: `(N, 3)` P(unstable, moving, static).
        enabled: False keeps every corner (the ablation's "filter off"); counts then show zero drops.
        static_threshold: None for the argmax rule, else the minimum P(static) to keep.

    Returns:
        `(N,)` bool keep mask, and the counts.
    """
    counts = FilterCounts(seen=len(class_probs))
    if not enabled:
        return np.ones(len(class_probs), bool), counts
    keep = static_mask(class_probs, static_threshold)
    cls = predicted_class(class_probs[~keep])
    for cid, name in enumerate(CLASS_NAMES):
        counts.dropped[name] = int(np.sum(cls == cid))
    counts.dropped["uncertain"] = int(np.sum(cls == -1))
    return keep, counts

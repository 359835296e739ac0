"""Notice a motion filter that drops nearly every corner: the classifier does not know the scene.

Weights that never saw a kind of scene can call nearly all of its corners "moving" and leave the estimator a
handful of tracks, while even the busiest synthetic street (crowds, a queue of cars) drops far fewer. No real scene
stays that dynamic, so past 75 % the run says so once, with what to do. `bench/mdnet_real_checks.py` measures
the dropped share of the shipped weights on the real EuRoC excerpt.
"""

from __future__ import annotations

from mdvio.frontend.motion_filter import FilterCounts


class FilterWatch:
    """Accumulates the filter's counts; `check` returns a warning once the dropped share stays above `max_share`."""

    def __init__(self, max_share: float = 0.75, min_seen: int = 1000) -> None:
        self.total = FilterCounts()
        self.max_share, self.min_seen = max_share, min_seen
        self.warned = False

    @property
    def dropped_share(self) -> float:
        """Share of the corners seen so far that the filter dropped (0 before any)."""
        return sum(self.total.dropped.values()) / self.total.seen if self.total.seen else 0.0

    def check(self, counts: FilterCounts) -> str | None:
        """Add one frame's counts; the warning text the first time the share is too high, else None."""
        self.total.add(counts)
        if self.warned or self.total.seen < self.min_seen or self.dropped_share <= self.max_share:
            return None
        self.warned = True
        dropped = self.total.dropped
        worst = max(dropped, key=lambda reason: dropped[reason])
        return (
            f"the motion filter dropped {100 * self.dropped_share:.0f} % of {self.total.seen} corners so far, most "
            f"as '{worst}': the classifier probably does not know this kind of scene (the shipped MD-Net saw "
            "streets); see what it sees with `vio classify`, or use --motion-filter off or weights trained on such "
            "images"
        )

"""The one stage timer: wall time of a `with` block, added to a dict of milliseconds per stage."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def timed(into: dict[str, float], name: str) -> Iterator[None]:
    """Add the block's wall time (ms) to `into[name]` (summed when a stage runs more than once)."""
    tic = time.perf_counter()
    try:
        yield
    finally:
        into[name] = into.get(name, 0.0) + 1e3 * (time.perf_counter() - tic)

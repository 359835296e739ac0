"""IMU holes the estimator must not integrate across: a run is split at each, the estimate re-initialised after it."""

from __future__ import annotations

import numpy as np

from mdvio.types import ImuBatch


def imu_gap_between(imu: ImuBatch, t0_ns: int, t1_ns: int, max_gap_ns: int) -> tuple[int, int] | None:
    """The first hole longer than `max_gap_ns` in the samples that `[t0_ns, t1_ns]`'s integration uses (the last
    sample at or before `t0_ns` to the first at or after `t1_ns`), as `(last stamp before, first after)`; None when
    there is none. Before the first sample or after the last there is nothing to split."""
    t = imu.t_ns
    if len(t) < 2 or t1_ns <= t0_ns:
        return None
    i0 = max(int(np.searchsorted(t, t0_ns, side="right")) - 1, 0)
    i1 = min(int(np.searchsorted(t, t1_ns, side="left")), len(t) - 1)
    if i1 <= i0:
        return None
    dt = np.diff(t[i0 : i1 + 1])
    j = int(np.argmax(dt > max_gap_ns))
    if dt[j] <= max_gap_ns:
        return None
    return int(t[i0 + j]), int(t[i0 + j + 1])

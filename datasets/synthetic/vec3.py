"""3-vector cross product for the renderer's per-quad maths.

`np.cross` is written for stacks of vectors and pays that generality on every single 3-vector call; the renderer
calls it tens of thousands of times a sequence (`bench/bench_synth.py` times rendering). Same floating-point
operations, so the same bits.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def cross3(a: np.ndarray | Sequence[float], b: np.ndarray | Sequence[float]) -> np.ndarray:
    """`a x b` for two 3-vectors (any sequence of 3 floats): `(3,)` float64."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])

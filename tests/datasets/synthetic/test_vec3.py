"""The renderer's cross product: numpy's bits, for any 3-vectors."""

import numpy as np

from mdvio.datasets.synthetic.vec3 import cross3


def test_cross3_is_numpys_cross_bit_for_bit(rng):
    a, b = rng.normal(size=(2, 500, 3)) * 10.0 ** rng.integers(-3, 4, size=(2, 500, 1))
    ours = np.array([cross3(x, y) for x, y in zip(a, b, strict=True)])
    assert np.array_equal(ours, np.cross(a, b))
    assert np.array_equal(cross3([0.0, 0.0, 1.0], [0.6, 0.8, 0.0]), [-0.8, 0.6, 0.0])

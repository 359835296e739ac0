"""Rigid-transform helpers: inverse, composition with points, validation of calibration matrices."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mdvio.calib.euroc_defaults import EUROC_T_B_C0
from mdvio.calib.transform import inv_T, make_T, transform_points, validate_T
from mdvio.errors import InputError


def test_inverse_and_points(rng):
    T_a_b = make_T(Rotation.random(random_state=3).as_matrix(), rng.normal(size=3))
    np.testing.assert_allclose(inv_T(T_a_b), np.linalg.inv(T_a_b), atol=1e-12)
    p_b = rng.normal(size=(10, 3))
    p_a = transform_points(T_a_b, p_b)
    np.testing.assert_allclose(p_a, (T_a_b @ np.column_stack([p_b, np.ones(10)]).T).T[:, :3], atol=1e-12)
    np.testing.assert_allclose(transform_points(inv_T(T_a_b), p_a), p_b, atol=1e-12)


def test_euroc_extrinsic_is_valid():
    np.testing.assert_array_equal(validate_T(EUROC_T_B_C0.tolist(), "cam0: T_BS"), EUROC_T_B_C0)


@pytest.mark.parametrize(
    ("T", "message"),
    [
        (np.eye(3), "expected a 4x4 matrix"),
        (np.diag([1.0, 1.0, 1.0, 2.0]), "last row"),
        (np.diag([1.0, 1.0, -1.0, 1.0]), "not a rotation"),  # a reflection
        (np.diag([1.01, 1.0, 1.0, 1.0]), "not a rotation"),
        (np.full((4, 4), np.nan), "NaN"),
        ([["a"] * 4] * 4, "not a numeric 4x4"),
    ],
)
def test_validate_rejects(T, message):
    with pytest.raises(InputError, match=f"cam0/sensor.yaml: field 'T_BS': .*{message}"):
        validate_T(T, "cam0/sensor.yaml: field 'T_BS'")


def test_validate_accepts_six_printed_digits():
    R = np.round(Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix(), 6)
    assert validate_T(make_T(R, [0.1, 0.2, 0.3]), "x").shape == (4, 4)

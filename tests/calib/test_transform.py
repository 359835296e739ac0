"""Rigid-transform helpers: inverse, composition with points, validation of calibration matrices."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mdvio.calib.euroc_defaults import EUROC_T_B_C0
from mdvio.calib.transform import extrinsic_error_T, inv_T, make_T, transform_points, validate_T
from mdvio.errors import InputError
from tests.helpers import axis_rotation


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


def test_extrinsic_error_is_yaw_pitch_roll_about_the_camera_axes_then_a_camera_frame_shift():
    roll, pitch, yaw = 10.0, -20.0, 30.0
    R = axis_rotation("z", yaw) @ axis_rotation("y", pitch) @ axis_rotation("x", roll)
    np.testing.assert_allclose(extrinsic_error_T((roll, pitch, yaw)), make_T(R, np.zeros(3)), atol=1e-12)
    reversed_order = axis_rotation("x", roll) @ axis_rotation("y", pitch) @ axis_rotation("z", yaw)
    assert np.abs(R - reversed_order).max() > 0.1  # the angles are large enough that the order shows
    T_err = extrinsic_error_T((roll, pitch, yaw, 0.01, -0.02, 0.5))
    np.testing.assert_allclose(T_err, make_T(R, [0.01, -0.02, 0.5]), atol=1e-12)
    # right-multiplied, the shift moves the stated camera along the true camera's own axes (here its z, forward)
    T_B_C_stated = EUROC_T_B_C0 @ extrinsic_error_T((0.0, 0.0, 0.0, 0.0, 0.0, 0.5))
    np.testing.assert_allclose(T_B_C_stated[:3, 3], EUROC_T_B_C0[:3, 3] + 0.5 * EUROC_T_B_C0[:3, 2], atol=1e-12)
    with pytest.raises(ValueError, match="3 or 6 numbers"):
        extrinsic_error_T((1.0, 2.0, 3.0, 4.0))

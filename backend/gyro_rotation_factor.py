"""A GTSAM factor tying two camera poses' relative rotation to the gyro's, with the gyro bias a variable.

For a moving start's bundle adjustment: a short, narrow-view window confuses rotation with sideways translation
(bas-relief), and the gyro knows the rotation up to its bias, which real IMUs have large (EuRoC's: 0.077 rad/s
about z), so the bias is estimated with the poses instead of being assumed.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np


@dataclass(frozen=True)
class GyroRotation:
    """The camera rotation `R_Ci_Cj` the gyro measured at bias `b0`, its first-order change with the bias
    (`R(b) = R(b0) Exp(J (b - b0))`, `J (3, 3)`, camera frame) and its white-noise sigma (rad)."""

    R_b0: np.ndarray
    J: np.ndarray
    sigma: float

    def at(self, bias: np.ndarray, b0: np.ndarray) -> np.ndarray:
        """The measured rotation at `bias`."""
        return self.R_b0 @ gtsam.Rot3.Expmap(self.J @ (np.asarray(bias) - b0)).matrix()


def log_rotation(R: np.ndarray) -> np.ndarray:
    """The rotation vector of a 3x3 rotation matrix."""
    return gtsam.Rot3.Logmap(gtsam.Rot3(R))


def gyro_rotation_error(meas: GyroRotation, b0: np.ndarray, R_i: np.ndarray, R_j: np.ndarray, b: np.ndarray):
    """`Log(R_meas(b)^T R_i^T R_j)` and its Jacobians in `R_i`, `R_j` (right perturbations) and `b`.

    Small-angle Jacobians (the error is a fraction of a degree where it matters)."""
    N = meas.R_b0.T @ R_i.T @ R_j  # the error at b = b0
    e = log_rotation(meas.at(b, b0).T @ R_i.T @ R_j)
    return e, -(R_j.T @ R_i), np.eye(3), -(N.T @ meas.J)


def gyro_rotation_factor(
    meas: GyroRotation, b0: np.ndarray, key_i: int, key_j: int, key_bias: int
) -> gtsam.CustomFactor:
    """A `CustomFactor` on Pose3 `key_i`, `key_j` and Vector3 `key_bias` (its error is 3-d, rotation only)."""

    def error(this: gtsam.CustomFactor, values: gtsam.Values, H: list[np.ndarray] | None) -> np.ndarray:
        R_i = values.atPose3(key_i).rotation().matrix()
        R_j = values.atPose3(key_j).rotation().matrix()
        e, H_i, H_j, H_b = gyro_rotation_error(meas, b0, R_i, R_j, values.atVector(key_bias))
        if H is not None:  # Pose3's tangent is (rotation, translation): the translation does not enter
            H[0] = np.hstack([H_i, np.zeros((3, 3))])
            H[1] = np.hstack([H_j, np.zeros((3, 3))])
            H[2] = H_b
        return e

    noise = gtsam.noiseModel.Isotropic.Sigma(3, meas.sigma)
    return gtsam.CustomFactor(noise, [key_i, key_j, key_bias], error)

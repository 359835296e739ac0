"""IMU noise model: continuous-time white-noise densities and bias random walks (Kalibr / EuRoC units)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mdvio.calib.yaml_fields import require_float

DEFAULT_GRAVITY = 9.81  # m/s^2, used only when a calibration gives none


@dataclass(frozen=True)
class ImuNoise:
    """Noise of a 6-axis IMU, as in EuRoC's `imu0/sensor.yaml` and Kalibr's `imu.yaml`.

    Densities are per sqrt(Hz): the discrete-time standard deviation of one sample is `density * sqrt(rate_hz)`.
    """

    gyro_noise_density: float  # rad/s/sqrt(Hz)
    gyro_random_walk: float  # rad/s^2/sqrt(Hz)
    accel_noise_density: float  # m/s^2/sqrt(Hz)
    accel_random_walk: float  # m/s^3/sqrt(Hz)
    rate_hz: float = 200.0
    gravity: float = DEFAULT_GRAVITY  # magnitude, m/s^2

    def scaled(self, factor: float) -> ImuNoise:
        """The same model with every density multiplied by `factor` (estimators often inflate the datasheet)."""
        return ImuNoise(
            self.gyro_noise_density * factor,
            self.gyro_random_walk * factor,
            self.accel_noise_density * factor,
            self.accel_random_walk * factor,
            self.rate_hz,
            self.gravity,
        )


def read_imu_noise(fields: dict, where: str | Path, rate_key: str) -> ImuNoise:
    """The noise model in a YAML mapping (EuRoC `imu0/sensor.yaml` or Kalibr `imu.yaml`).

    Both formats share the density and random-walk keys (and the optional `gravity_magnitude`); only the rate's
    key differs (`rate_key`). Errors name `where` and the field.
    """

    def density(key: str) -> float:
        return require_float(fields, key, where, positive=True)

    has_gravity = "gravity_magnitude" in fields
    return ImuNoise(
        gyro_noise_density=density("gyroscope_noise_density"),
        gyro_random_walk=density("gyroscope_random_walk"),
        accel_noise_density=density("accelerometer_noise_density"),
        accel_random_walk=density("accelerometer_random_walk"),
        rate_hz=density(rate_key),
        gravity=density("gravity_magnitude") if has_gravity else DEFAULT_GRAVITY,
    )

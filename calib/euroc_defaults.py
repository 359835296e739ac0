"""EuRoC MAV (VI-Sensor) calibration values, so the synthetic generator and tests work without the dataset.

Values copied from EuRoC's `mav0/cam0/sensor.yaml` and `mav0/imu0/sensor.yaml` (ASL/ETH Zurich).
"""

from __future__ import annotations

import numpy as np

from mdvio.calib.imu_noise import ImuNoise

EUROC_IMU_NOISE = ImuNoise(
    gyro_noise_density=1.6968e-04,
    gyro_random_walk=1.9393e-05,
    accel_noise_density=2.0000e-3,
    accel_random_walk=3.0000e-3,
    rate_hz=200.0,
)

EUROC_CAM0_RESOLUTION = (752, 480)  # (width, height)
EUROC_CAM0_INTRINSICS = (458.654, 457.296, 367.215, 248.375)  # fu, fv, cu, cv
EUROC_CAM0_RADTAN = (-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05)  # k1, k2, p1, p2
EUROC_CAM0_RATE_HZ = 20.0

# cam0 pose in the body (IMU) frame: EuRoC's T_BS, i.e. T_B_C.
EUROC_T_B_C0 = np.array(
    [
        [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975],
        [0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768],
        [-0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949],
        [0.0, 0.0, 0.0, 1.0],
    ]
)

# cam1 (right) pose in the body frame: the stereo partner of cam0, ~11 cm to its side.
EUROC_T_B_C1 = np.array(
    [
        [0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556],
        [0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024],
        [-0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038],
        [0.0, 0.0, 0.0, 1.0],
    ]
)

"""Calibration: camera models (`camera`), rigid transforms (`transform`), calibrated sensors (`sensors`), IMU noise
(`imu_noise`), and the EuRoC (`euroc_yaml`) and Kalibr (`kalibr_yaml`) file formats."""

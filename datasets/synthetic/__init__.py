"""The synthetic street generator: world, motion, IMU, rendering, feature tracks, EuRoC-layout output."""

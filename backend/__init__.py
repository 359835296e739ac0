"""The sliding-window VIO backend: GTSAM IMU preintegration, smart factors, the fixed-lag smoother."""

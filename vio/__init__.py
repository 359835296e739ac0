"""mdvio: sliding-window visual-inertial odometry with MD-Net motion-attribute features."""

__version__ = "0.1.0"

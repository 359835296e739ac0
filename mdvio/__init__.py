"""mdvio: sliding-window visual-inertial odometry with MD-Net motion-attribute features.

The package's bottom layer lives here (errors, the packets the layers pass, class ids); each of the
repository's top-level folders installs as a subpackage: `mdvio.calib`, `mdvio.eval`, `mdvio.datasets`,
`mdvio.frontend`, `mdvio.backend` and, on top, `mdvio.vio` (the pipeline and the `vio` command).
"""

__version__ = "0.1.0"

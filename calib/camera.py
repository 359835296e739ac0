"""Camera models: pinhole with radial-tangential (EuRoC, Kalibr `radtan`) or equidistant (Kalibr `equidistant`,
OpenCV fisheye) distortion. Project, unproject, undistort points and images; they agree with OpenCV.

Pixels are `(u, v)` with the origin at the centre of the top-left pixel; "normalised" coordinates are undistorted
`(x/z, y/z)`; arrays of points are `(N, 2)` or `(N, 3)`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import cv2
import numpy as np

from mdvio.calib.yaml_fields import require_numbers, require_str
from mdvio.errors import InputError

NEWTON_MAX_ITERS = 50
NEWTON_STEP_TOL = 1e-15  # stop once every Newton step is below this (normalised units)
UNDISTORT_RESIDUAL_TOL = 1e-10  # a point that re-distorts worse than this did not converge -> NaN


@dataclass(eq=False)
class CameraModel:
    """Intrinsics `fx, fy, cx, cy` (px), image size `width x height` (px) and distortion coefficients `dist`.

    Subclasses implement the distortion on normalised coordinates; this class adds the pinhole part.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    dist: np.ndarray

    kalibr_name: ClassVar[str] = ""  # Kalibr `distortion_model`
    euroc_name: ClassVar[str] = ""  # EuRoC sensor.yaml `distortion_model`
    n_dist: ClassVar[int] = 0

    def __post_init__(self) -> None:
        self.dist = np.asarray(self.dist, dtype=float).reshape(-1)
        if self.dist.size != self.n_dist:
            raise ValueError(f"{type(self).__name__} takes {self.n_dist} distortion coefficients, got {self.dist}")
        self.width, self.height = int(self.width), int(self.height)
        self.fx, self.fy, self.cx, self.cy = (float(v) for v in (self.fx, self.fy, self.cx, self.cy))

    @property
    def K(self) -> np.ndarray:
        """The 3x3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def intrinsics(self) -> tuple[float, float, float, float]:
        """`(fu, fv, cu, cv)` as EuRoC and Kalibr write them."""
        return (self.fx, self.fy, self.cx, self.cy)

    @property
    def resolution(self) -> tuple[int, int]:
        """`(width, height)` in pixels."""
        return (self.width, self.height)

    # --- the distortion, on normalised coordinates (subclasses) ---

    def distort_normalised(self, xy: np.ndarray) -> np.ndarray:
        """Undistorted normalised `(N, 2)` -> distorted normalised `(N, 2)`."""
        raise NotImplementedError

    def undistort_normalised(self, xy_d: np.ndarray) -> np.ndarray:
        """Distorted normalised `(N, 2)` -> undistorted normalised `(N, 2)`; NaN where it does not converge."""
        raise NotImplementedError

    # --- the pinhole part ---

    def _to_pixels(self, xy: np.ndarray) -> np.ndarray:
        return np.column_stack([self.fx * xy[:, 0] + self.cx, self.fy * xy[:, 1] + self.cy])

    def _from_pixels(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        return np.column_stack([(uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy])

    def distort(self, xy: np.ndarray) -> np.ndarray:
        """Normalised `(N, 2)` -> distorted pixels `(N, 2)`."""
        return self._to_pixels(self.distort_normalised(np.asarray(xy, dtype=float).reshape(-1, 2)))

    def project(self, p_C: np.ndarray) -> np.ndarray:
        """Points in the camera frame `(N, 3)` -> pixels `(N, 2)`, distortion applied; NaN for z <= 0."""
        p_C = np.asarray(p_C, dtype=float).reshape(-1, 3)
        z = np.where(p_C[:, 2] > 0, p_C[:, 2], np.nan)
        return self.distort(p_C[:, :2] / z[:, None])

    def undistort_points(self, uv: np.ndarray) -> np.ndarray:
        """Distorted pixels `(N, 2)` -> normalised `(N, 2)` (x/z, y/z); NaN where the inversion fails."""
        return self.undistort_normalised(self._from_pixels(uv))

    def unproject(self, uv: np.ndarray) -> np.ndarray:
        """Distorted pixels `(N, 2)` -> unit bearing vectors `(N, 3)` in the camera frame."""
        xy = self.undistort_points(uv)
        rays = np.column_stack([xy, np.ones(len(xy))])
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def in_image(self, uv: np.ndarray, border_px: float = 0.0) -> np.ndarray:
        """`(N,)` bool: the pixel lies inside the image, at least `border_px` from its edge."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        return (
            (uv[:, 0] >= -0.5 + border_px)
            & (uv[:, 0] <= self.width - 0.5 - border_px)
            & (uv[:, 1] >= -0.5 + border_px)
            & (uv[:, 1] <= self.height - 0.5 - border_px)
        )

    def undistort_map(self, K_new: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """For each pixel of the undistorted image (intrinsics `K_new`, default `K`), where to sample the
        distorted one: `(map_x, map_y)`, each `(H, W)` float32, as `cv2.initUndistortRectifyMap` gives."""
        K_new = self.K if K_new is None else np.asarray(K_new, dtype=float)
        u, v = np.meshgrid(np.arange(self.width, dtype=float), np.arange(self.height, dtype=float))
        xy = np.column_stack([(u.ravel() - K_new[0, 2]) / K_new[0, 0], (v.ravel() - K_new[1, 2]) / K_new[1, 1]])
        uv_d = self.distort(xy).astype(np.float32)
        return uv_d[:, 0].reshape(self.height, self.width), uv_d[:, 1].reshape(self.height, self.width)

    def undistort_image(
        self, img: np.ndarray, K_new: np.ndarray | None = None, interpolation: int = cv2.INTER_LINEAR
    ) -> np.ndarray:
        """The image `(H, W[, C])` resampled to the undistorted pinhole camera `K_new` (default `K`)."""
        map_x, map_y = self.undistort_map(K_new)
        return cv2.remap(img, map_x, map_y, interpolation, borderMode=cv2.BORDER_CONSTANT, borderValue=0)


@dataclass(eq=False)
class PinholeRadtan(CameraModel):
    """Radial-tangential (plumb-bob) distortion `dist = (k1, k2, p1, p2)`, OpenCV's model without k3."""

    kalibr_name: ClassVar[str] = "radtan"
    euroc_name: ClassVar[str] = "radial-tangential"
    n_dist: ClassVar[int] = 4

    def distort_normalised(self, xy: np.ndarray) -> np.ndarray:
        """Undistorted normalised `(N, 2)` -> distorted normalised `(N, 2)`."""
        k1, k2, p1, p2 = self.dist
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        radial = 1.0 + k1 * r2 + k2 * r2 * r2
        x_d = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        y_d = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return np.column_stack([x_d, y_d])

    def _distortion_jacobian(self, xy: np.ndarray) -> np.ndarray:
        """The Jacobian d distort_normalised / d xy, `(N, 2, 2)`."""
        k1, k2, p1, p2 = self.dist
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        radial = 1.0 + k1 * r2 + k2 * r2 * r2
        d_radial_d_r2 = k1 + 2.0 * k2 * r2
        J = np.empty((len(xy), 2, 2))
        J[:, 0, 0] = radial + 2.0 * x * x * d_radial_d_r2 + 2.0 * p1 * y + 6.0 * p2 * x
        J[:, 0, 1] = 2.0 * x * y * d_radial_d_r2 + 2.0 * p1 * x + 2.0 * p2 * y
        J[:, 1, 0] = 2.0 * x * y * d_radial_d_r2 + 2.0 * p1 * x + 2.0 * p2 * y
        J[:, 1, 1] = radial + 2.0 * y * y * d_radial_d_r2 + 6.0 * p1 * y + 2.0 * p2 * x
        return J

    def undistort_normalised(self, xy_d: np.ndarray) -> np.ndarray:
        """Distorted normalised `(N, 2)` -> undistorted normalised `(N, 2)` by Newton's method.

        Newton rather than OpenCV's default fixed-point loop: with EuRoC's k1 = -0.28 that loop's 5 iterations
        stop visibly short in the corners (`tests/calib/test_camera.py::test_radtan_beats_opencv_default_iterations`).
        """
        xy_d = np.asarray(xy_d, dtype=float).reshape(-1, 2)
        xy = xy_d.copy()
        for _ in range(NEWTON_MAX_ITERS):
            residual = self.distort_normalised(xy) - xy_d
            step = _solve_2x2(self._distortion_jacobian(xy), residual)
            xy -= step
            if not np.nanmax(np.abs(step), initial=0.0) > NEWTON_STEP_TOL:
                break
        bad = ~(np.abs(self.distort_normalised(xy) - xy_d).max(axis=1) < UNDISTORT_RESIDUAL_TOL)
        xy[bad] = np.nan
        return xy


def _solve_2x2(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """`J^-1 b` for `J (N, 2, 2)`, `b (N, 2)`, in closed form so one singular point gives NaN, not an exception."""
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        x0 = (J[:, 1, 1] * b[:, 0] - J[:, 0, 1] * b[:, 1]) / det
        x1 = (J[:, 0, 0] * b[:, 1] - J[:, 1, 0] * b[:, 0]) / det
    return np.column_stack([x0, x1])


@dataclass(eq=False)
class PinholeEquidistant(CameraModel):
    """Equidistant (Kannala-Brandt) distortion `dist = (k1, k2, k3, k4)`: Kalibr `equidistant`, OpenCV fisheye.

    A ray at angle theta from the optical axis lands at distorted radius
    theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8) on the normalised plane.
    """

    kalibr_name: ClassVar[str] = "equidistant"
    euroc_name: ClassVar[str] = "equidistant"
    n_dist: ClassVar[int] = 4

    def _theta_d(self, theta: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = self.dist
        t2 = theta * theta
        return theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))

    def _d_theta_d(self, theta: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = self.dist
        t2 = theta * theta
        return 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)))

    def _distort_rays(self, direction: np.ndarray, rho: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Distorted normalised points for rays with in-plane part `direction * rho` and depth `z`."""
        theta_d = self._theta_d(np.arctan2(rho, z))
        return direction * theta_d[:, None]

    @staticmethod
    def _split(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rho = np.linalg.norm(xy, axis=1)
        safe = np.where(rho > 0, rho, 1.0)
        return xy / safe[:, None], rho

    def distort_normalised(self, xy: np.ndarray) -> np.ndarray:
        """Undistorted normalised `(N, 2)` -> distorted normalised `(N, 2)`."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        direction, rho = self._split(xy)
        return self._distort_rays(direction, rho, np.ones(len(xy)))

    def project(self, p_C: np.ndarray) -> np.ndarray:
        """Points in the camera frame `(N, 3)` -> pixels `(N, 2)`; rays beyond 90 degrees are projected too
        (a fisheye sees them); only the optical centre itself gives NaN."""
        p_C = np.asarray(p_C, dtype=float).reshape(-1, 3)
        direction, rho = self._split(p_C[:, :2])
        at_centre = (rho == 0) & ~(p_C[:, 2] > 0)
        xy_d = self._distort_rays(direction, rho, p_C[:, 2])
        xy_d[at_centre] = np.nan
        return self._to_pixels(xy_d)

    def _solve_theta(self, theta_d: np.ndarray) -> np.ndarray:
        """The ray angle theta `(N,)` for each distorted radius, by Newton's method; NaN where it fails."""
        theta = theta_d.copy()
        for _ in range(NEWTON_MAX_ITERS):
            step = (self._theta_d(theta) - theta_d) / self._d_theta_d(theta)
            theta = theta - step
            if not np.nanmax(np.abs(step), initial=0.0) > NEWTON_STEP_TOL:
                break
        ok = (np.abs(self._theta_d(theta) - theta_d) < UNDISTORT_RESIDUAL_TOL) & (theta >= 0) & (theta < np.pi)
        return np.where(ok, theta, np.nan)

    def undistort_normalised(self, xy_d: np.ndarray) -> np.ndarray:
        """Distorted normalised `(N, 2)` -> undistorted normalised `(N, 2)`; NaN for rays at or beyond 90 degrees."""
        xy_d = np.asarray(xy_d, dtype=float).reshape(-1, 2)
        direction, theta_d = self._split(xy_d)
        theta = self._solve_theta(theta_d)
        rho = np.where(theta < np.pi / 2, np.tan(theta), np.nan)
        return direction * rho[:, None]

    def unproject(self, uv: np.ndarray) -> np.ndarray:
        """Distorted pixels `(N, 2)` -> unit bearings `(N, 3)`, including rays beyond 90 degrees."""
        direction, theta_d = self._split(self._from_pixels(uv))
        theta = self._solve_theta(theta_d)
        return np.column_stack([direction * np.sin(theta)[:, None], np.cos(theta)])


CAMERA_MODELS: dict[str, type[CameraModel]] = {
    "radtan": PinholeRadtan,
    "radial-tangential": PinholeRadtan,
    "plumb_bob": PinholeRadtan,
    "equidistant": PinholeEquidistant,
    "equi": PinholeEquidistant,
    "fisheye": PinholeEquidistant,
    "kannala-brandt": PinholeEquidistant,
}


def camera_class(model: str) -> type[CameraModel]:
    """The class for a distortion-model name (`radtan`, `radial-tangential`, `equidistant`, `fisheye`, ...),
    optionally prefixed by `pinhole-`; InputError for an unknown name."""
    key = model.strip().lower()
    key = key.removeprefix("pinhole-").removeprefix("pinhole_")
    if key not in CAMERA_MODELS:
        raise InputError(f"unknown camera/distortion model {model!r} (known: {', '.join(sorted(CAMERA_MODELS))})")
    return CAMERA_MODELS[key]


def make_camera(
    model: str,
    intrinsics: tuple[float, float, float, float],
    dist: np.ndarray | tuple[float, ...],
    resolution: tuple[int, int],
) -> CameraModel:
    """A camera from calibration-file values: distortion model name, `(fu, fv, cu, cv)`, coefficients,
    `(width, height)`. InputError for an unknown model or a wrong number of values."""
    cls = camera_class(model)
    fuv_cuv = tuple(float(v) for v in intrinsics)
    dist = np.asarray(dist, dtype=float).reshape(-1)
    if len(fuv_cuv) != 4:
        raise InputError(f"field 'intrinsics' must be 4 values (fu, fv, cu, cv), got {len(fuv_cuv)}")
    if dist.size != cls.n_dist:
        raise InputError(f"field 'distortion': model {model!r} takes {cls.n_dist} coefficients, got {dist.size}")
    if len(resolution) != 2 or any(float(r) != int(r) for r in resolution):
        raise InputError(f"field 'resolution' must be integer (width, height), got {list(resolution)}")
    if not np.all(np.isfinite(fuv_cuv)) or not np.all(np.isfinite(dist)):
        raise InputError("field 'intrinsics' or 'distortion' holds NaN or inf")
    if fuv_cuv[0] <= 0 or fuv_cuv[1] <= 0 or min(resolution) <= 0:
        raise InputError(f"field 'intrinsics' or 'resolution': focal lengths and size must be positive, got {fuv_cuv}")
    return cls(int(resolution[0]), int(resolution[1]), *fuv_cuv, dist)


def read_pinhole_camera(fields: dict, where: str | Path, dist_key: str) -> CameraModel:
    """The pinhole camera described by a YAML mapping (EuRoC `sensor.yaml` or a Kalibr camchain entry).

    Both formats name `camera_model`, `distortion_model`, `intrinsics` and `resolution` alike and differ only in
    the key of the coefficients (`dist_key`). Errors name `where` (the file, or file and camera) and the field.
    """
    camera_model = require_str(fields, "camera_model", where)
    if camera_model != "pinhole":
        raise InputError(f"{where}: field 'camera_model' is {camera_model!r}; only 'pinhole' is supported")
    distortion_model = require_str(fields, "distortion_model", where)
    try:
        n_dist = camera_class(distortion_model).n_dist
    except InputError as err:
        raise InputError(f"{where}: field 'distortion_model': {err}") from None
    resolution = require_numbers(fields, "resolution", where, count=2)
    try:
        return make_camera(
            distortion_model,
            tuple(require_numbers(fields, "intrinsics", where, count=4)),
            require_numbers(fields, dist_key, where, count=n_dist),
            tuple(resolution),
        )
    except InputError as err:
        raise InputError(f"{where}: {err}") from None

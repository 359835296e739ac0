"""WGS84 geodetic <-> ECEF <-> local ENU conversions for RTK/GPS ground truth."""

from __future__ import annotations

import numpy as np

WGS84_A = 6378137.0  # semi-major axis, m
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared


def geodetic_to_ecef(lat_deg: np.ndarray, lon_deg: np.ndarray, alt_m: np.ndarray) -> np.ndarray:
    """WGS84 latitude/longitude (degrees) and ellipsoidal height (m) to ECEF `(N, 3)` metres."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
    x = (n + alt_m) * np.cos(lat) * np.cos(lon)
    y = (n + alt_m) * np.cos(lat) * np.sin(lon)
    z = (n * (1.0 - WGS84_E2) + alt_m) * np.sin(lat)
    return np.stack([x, y, z], axis=-1)


def ecef_to_geodetic(ecef: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ECEF `(N, 3)` to WGS84 latitude, longitude (degrees) and height (m).

    Fixed-point iteration on latitude; converges to far below a millimetre in a few steps away from the poles.
    """
    x, y, z = np.asarray(ecef, dtype=float).T
    lon = np.arctan2(y, x)
    rho = np.hypot(x, y)
    lat = np.arctan2(z, rho * (1.0 - WGS84_E2))
    for _ in range(10):
        n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
        alt = rho / np.cos(lat) - n
        lat = np.arctan2(z, rho * (1.0 - WGS84_E2 * n / (n + alt)))
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
    alt = rho / np.cos(lat) - n
    return np.degrees(lat), np.degrees(lon), alt


def _R_enu_ecef(lat0_deg: float, lon0_deg: float) -> np.ndarray:
    """Rotation taking ECEF vectors into the ENU frame at (lat0, lon0)."""
    lat, lon = np.radians(lat0_deg), np.radians(lon0_deg)
    sl, cl, sp, cp = np.sin(lon), np.cos(lon), np.sin(lat), np.cos(lat)
    return np.array([[-sl, cl, 0.0], [-sp * cl, -sp * sl, cp], [cp * cl, cp * sl, sp]])


def geodetic_to_enu(
    lat_deg: np.ndarray, lon_deg: np.ndarray, alt_m: np.ndarray, origin: tuple[float, float, float]
) -> np.ndarray:
    """Geodetic coordinates to local East-North-Up `(N, 3)` metres around `origin` (lat, lon, alt)."""
    ecef = geodetic_to_ecef(np.asarray(lat_deg), np.asarray(lon_deg), np.asarray(alt_m))
    ecef0 = geodetic_to_ecef(np.array(origin[0]), np.array(origin[1]), np.array(origin[2]))
    return (ecef - ecef0) @ _R_enu_ecef(origin[0], origin[1]).T


def enu_to_geodetic(enu: np.ndarray, origin: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local ENU `(N, 3)` metres around `origin` (lat, lon, alt) back to latitude, longitude, height."""
    ecef0 = geodetic_to_ecef(np.array(origin[0]), np.array(origin[1]), np.array(origin[2]))
    ecef = np.asarray(enu, dtype=float) @ _R_enu_ecef(origin[0], origin[1]) + ecef0
    return ecef_to_geodetic(ecef)

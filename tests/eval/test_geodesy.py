"""WGS84 <-> ENU: exact round trips at the millimetre over 10 km, and known reference values."""

import numpy as np
import pytest

from mdvio.eval.geodesy import WGS84_A, enu_to_geodetic, geodetic_to_ecef, geodetic_to_enu


def test_ecef_reference_points():
    np.testing.assert_allclose(geodetic_to_ecef(np.array(0.0), np.array(0.0), np.array(0.0)), [WGS84_A, 0, 0])
    # The pole lies at the semi-minor axis b = a (1 - f).
    pole = geodetic_to_ecef(np.array(90.0), np.array(0.0), np.array(0.0))
    assert pole[2] == pytest.approx(6356752.314245, abs=1e-5)


@pytest.mark.parametrize("origin", [(47.3769, 8.5417, 408.0), (-33.86, 151.21, 20.0), (64.1, -21.9, 5.0)])
def test_enu_round_trip_over_10_km_is_exact_to_a_millimetre(rng, origin):
    enu = np.column_stack([rng.uniform(-10e3, 10e3, 500), rng.uniform(-10e3, 10e3, 500), rng.uniform(-100, 100, 500)])
    lat, lon, alt = enu_to_geodetic(enu, origin)
    back = geodetic_to_enu(lat, lon, alt, origin)
    assert np.abs(back - enu).max() < 1e-3


def test_enu_axes_point_east_north_up():
    origin = (45.0, 7.0, 100.0)
    lat, lon, alt = np.array([45.0, 45.001, 45.0]), np.array([7.001, 7.0, 7.0]), np.array([100.0, 100.0, 110.0])
    enu = geodetic_to_enu(lat, lon, alt, origin)
    assert enu[0, 0] > 70 and abs(enu[0, 1]) < 0.01  # 0.001 deg of longitude at 45 deg: ~78.8 m east
    assert enu[1, 1] > 110 and abs(enu[1, 0]) < 1e-6  # 0.001 deg of latitude: ~111.1 m north
    np.testing.assert_allclose(enu[2], [0.0, 0.0, 10.0], atol=1e-6)

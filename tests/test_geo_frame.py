"""The local frame: sub-millimetre round trips, north-up axes, any hemisphere, the antimeridian."""

import numpy as np
import pytest
from pyproj import Geod

from geo.frame import LocalFrame

CENTRES = [
    (36.0, 120.12),
    (-33.9, 151.2),
    (64.1, -21.9),
    (78.2, 15.6),
    (-77.8, 166.7),
    (0.0, 179.999),
    (-17.0, -179.99),
    (51.5, -0.12),
]


@pytest.mark.parametrize("lat0, lon0", CENTRES)
def test_round_trip_within_20_km(lat0, lon0):
    f = LocalFrame(lat0, lon0)
    rng = np.random.default_rng(0)
    r = 20_000 * np.sqrt(rng.random(2000))
    t = 2 * np.pi * rng.random(2000)
    x, y = r * np.cos(t), r * np.sin(t)
    lon, lat = f.to_wgs84(x, y)
    assert np.all((lon >= -180) & (lon < 180))
    x2, y2 = f.to_local(lon, lat)
    assert np.max(np.hypot(x2 - x, y2 - y)) < 1e-3


@pytest.mark.parametrize("lat0, lon0", CENTRES)
def test_axes_point_east_and_north_with_true_distances(lat0, lon0):
    f = LocalFrame(lat0, lon0)
    geod = Geod(ellps="WGS84")
    for az, (ex, ey) in [(0, (0, 1)), (90, (1, 0))]:
        lon, lat, _ = geod.fwd(lon0, lat0, az, 5000.0)
        x, y = f.to_local(np.array([lon]), np.array([lat]))
        assert x[0] == pytest.approx(5000.0 * ex, abs=1e-3)
        assert y[0] == pytest.approx(5000.0 * ey, abs=1e-3)

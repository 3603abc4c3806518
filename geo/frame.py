"""The local metric frame: metres east/north of the area's centre.

An azimuthal equidistant projection on the area's own centre keeps north up everywhere (a UTM
grid is rotated against north away from its central meridian) and keeps distance errors far
below a centimetre within 20 km, in both hemispheres, near the poles and across the antimeridian.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from pyproj import CRS, Transformer
from shapely.geometry.base import BaseGeometry


def wrap_longitudes(lon: np.ndarray) -> np.ndarray:
    """Bring longitudes back into [-180, 180)."""
    return (np.asarray(lon, dtype=float) + 180.0) % 360.0 - 180.0


@dataclass(frozen=True)
class LocalFrame:
    """Azimuthal equidistant frame centred on (lat0, lon0); x east, y north, metres."""

    lat0: float
    lon0: float
    _fwd: Transformer = field(init=False, repr=False, compare=False)
    _inv: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        crs = CRS.from_proj4(
            f"+proj=aeqd +lat_0={self.lat0!r} +lon_0={self.lon0!r} +x_0=0 +y_0=0 "
            "+ellps=WGS84 +units=m +no_defs"
        )
        object.__setattr__(self, "_fwd", Transformer.from_crs("EPSG:4326", crs, always_xy=True))
        object.__setattr__(self, "_inv", Transformer.from_crs(crs, "EPSG:4326", always_xy=True))

    @classmethod
    def centred_on(cls, geometry: BaseGeometry) -> "LocalFrame":
        """Frame centred on a lon/lat geometry's centroid (longitudes already unwrapped)."""
        c = geometry.centroid
        return cls(lat0=float(c.y), lon0=float(wrap_longitudes(np.array([c.x]))[0]))

    def to_local(self, lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """WGS84 degrees -> local metres (arrays in, arrays out)."""
        x, y = self._fwd.transform(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
        return np.asarray(x), np.asarray(y)

    def to_wgs84(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Local metres -> WGS84 degrees, longitudes in [-180, 180)."""
        lon, lat = self._inv.transform(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        return wrap_longitudes(lon), np.asarray(lat)

    def geometry_to_local(self, geometry: BaseGeometry) -> BaseGeometry:
        """Project a lon/lat shapely geometry into the frame."""
        return shapely.transform(
            geometry, lambda xy: np.column_stack(self.to_local(xy[:, 0], xy[:, 1]))
        )

    def geometry_to_wgs84(self, geometry: BaseGeometry) -> BaseGeometry:
        """Project a local shapely geometry back to lon/lat."""
        return shapely.transform(
            geometry, lambda xy: np.column_stack(self.to_wgs84(xy[:, 0], xy[:, 1]))
        )

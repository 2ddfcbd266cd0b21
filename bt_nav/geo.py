"""Navigation maths on WGS84: geodesics, a local metric frame, magnetic declination, angles.

Geodesics come from GeographicLib's C library (Karney's algorithms, the field's standard) as PROJ ships
it, through pyproj's `Geod`, and declination from the World Magnetic Model 2025 via pygeomag, as
docs/design.md#coordinates-and-navigation requires: no flat-earth shortcuts. The C solve takes about
1 µs where the pure-Python geographiclib takes about 60 µs, and a tree solves one per GPS fix.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from bt_nav.errors import ConfigError

if TYPE_CHECKING:
    from pygeomag import GeoMag
    from pyproj import Geod

WGS84_A_M = 6378137.0
"""WGS84 semi-major axis (m)."""
WGS84_F = 1.0 / 298.257223563
"""WGS84 flattening."""


@lru_cache(maxsize=1)
def _wgs84() -> Geod:
    from pyproj import Geod  # imported lazily: pyproj's import takes about 0.2 s, too long for every command

    return Geod(a=WGS84_A_M, f=WGS84_F)


def distance_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Geodesic distance between two points on WGS84, in metres."""
    return distance_and_bearing(lat1_deg, lon1_deg, lat2_deg, lon2_deg)[0]


def bearing_deg(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Forward azimuth from point 1 to point 2 at point 1, clockwise from true north, in [0, 360)."""
    return distance_and_bearing(lat1_deg, lon1_deg, lat2_deg, lon2_deg)[1]


def distance_and_bearing(
    lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float
) -> tuple[float, float]:
    """Distance (m) and forward azimuth (deg, [0, 360)) from point 1 to point 2, in one solve."""
    azimuth_deg, _, distance = _wgs84().inv(lon1_deg, lat1_deg, lon2_deg, lat2_deg)
    return float(distance), wrap_360(azimuth_deg)


def destination(lat_deg: float, lon_deg: float, azimuth_deg: float, distance_m: float) -> tuple[float, float]:
    """The point (lat, lon in degrees) `distance_m` along the geodesic leaving at `azimuth_deg`."""
    lon2_deg, lat2_deg, _ = _wgs84().fwd(lon_deg, lat_deg, azimuth_deg, distance_m)
    return float(lat2_deg), float(lon2_deg)


def wrap_360(angle_deg: float) -> float:
    """Wrap an angle to [0, 360)."""
    wrapped = math.fmod(angle_deg, 360.0)
    if wrapped < 0.0:
        wrapped += 360.0
    return 0.0 if wrapped >= 360.0 else wrapped


def wrap_180(angle_deg: float) -> float:
    """Wrap an angle to (-180, 180]."""
    wrapped = wrap_360(angle_deg)
    return wrapped - 360.0 if wrapped > 180.0 else wrapped


def signed_turn_deg(from_heading_deg: float, to_heading_deg: float) -> float:
    """The shortest turn from one heading to another: positive clockwise (right), in (-180, 180]."""
    return wrap_180(to_heading_deg - from_heading_deg)


@dataclass(frozen=True, slots=True)
class LocalFrame:
    """A local east-north-up frame tangent to WGS84 at a reference point, for the simulator.

    Points within a park (a few hundred metres) map to metres with sub-millimetre error; the
    conversion uses the ellipsoid's radii of curvature at the reference latitude.

    Args:
        lat0_deg: Reference latitude in degrees.
        lon0_deg: Reference longitude in degrees.
    """

    lat0_deg: float
    lon0_deg: float

    @property
    def _metres_per_degree(self) -> tuple[float, float]:
        a, f = WGS84_A_M, WGS84_F
        e2 = f * (2.0 - f)
        phi = math.radians(self.lat0_deg)
        w = math.sqrt(1.0 - e2 * math.sin(phi) ** 2)
        meridional = a * (1.0 - e2) / w**3
        prime_vertical = a / w
        return math.radians(prime_vertical * math.cos(phi)), math.radians(meridional)

    def to_enu(
        self, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Project latitude/longitude (degrees) to east/north metres from the reference point."""
        m_east, m_north = self._metres_per_degree
        east = (np.asarray(lon_deg, dtype=float) - self.lon0_deg) * m_east
        north = (np.asarray(lat_deg, dtype=float) - self.lat0_deg) * m_north
        return east, north

    def to_geodetic(
        self, east_m: npt.ArrayLike, north_m: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Inverse of `to_enu`: east/north metres back to latitude/longitude in degrees."""
        m_east, m_north = self._metres_per_degree
        lat = self.lat0_deg + np.asarray(north_m, dtype=float) / m_north
        lon = self.lon0_deg + np.asarray(east_m, dtype=float) / m_east
        return lat, lon


@lru_cache(maxsize=1)
def _geomag() -> GeoMag:
    from pygeomag import GeoMag  # imported lazily: its coefficient load is slow

    return GeoMag()


def decimal_year(when: dt.date | dt.datetime) -> float:
    """A date as a decimal year (2026-07-02 -> about 2026.5), as the WMM expects."""
    day = when.date() if isinstance(when, dt.datetime) else when
    start = dt.date(day.year, 1, 1)
    length = (dt.date(day.year + 1, 1, 1) - start).days
    return day.year + (day - start).days / length


@lru_cache(maxsize=4096)
def _declination_cached(lat_q: float, lon_q: float, year_q: float) -> float:
    return float(_geomag().calculate(glat=lat_q, glon=lon_q, alt=0.0, time=year_q).d)


def declination_deg(lat_deg: float, lon_deg: float, when: dt.date | dt.datetime) -> float:
    """Magnetic declination (east positive) from WMM2025 at a place and date, in degrees.

    Results are cached on a 0.01° / 0.01-year grid (about 1 km and 4 days), far finer than the
    model's own variation, so a control loop can call this on every fix.

    Raises:
        ConfigError: The date lies outside the model's validity (WMM2025: 2025.0 to 2030.0).
    """
    year = round(decimal_year(when), 2)
    try:
        return _declination_cached(round(lat_deg, 2), round(lon_deg, 2), year)
    except ValueError as error:
        model = _geomag()
        start, end = model.life_span
        raise ConfigError(
            f"Expected a date within {model.model}'s validity ({start:.1f} to {end:.1f}) for magnetic "
            f"declination, actually: {when.isoformat()} (decimal year {year:.2f})"
        ) from error


def true_heading_deg(
    magnetic_deg: float, lat_deg: float, lon_deg: float, when: dt.date | dt.datetime
) -> float:
    """True heading = magnetic heading + declination, wrapped to [0, 360)."""
    return wrap_360(magnetic_deg + declination_deg(lat_deg, lon_deg, when))

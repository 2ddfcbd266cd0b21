"""Cutting map geometry to a lon/lat box: points kept or dropped, lines cut, polygons clipped.

A map extract holds every way that touches its box with all of its nodes, so paths and areas reach
beyond it; an imported world is cut to the box with shapely (GEOS), the field's geometry library: a
line that leaves and re-enters the box becomes two, a polygon that the box cuts in two becomes two, each
closed along the box's edge. At a park's scale a straight edge in degrees is straight in metres to well
under a millimetre.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely

from bt_nav.errors import ConfigError

LonLat = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Box:
    """A lon/lat box, degrees: west and east longitudes, south and north latitudes."""

    west: float
    south: float
    east: float
    north: float

    def contains(self, lonlat: LonLat) -> npt.NDArray[np.bool_]:
        """Whether each lon/lat point (shape (N, 2) or (2,)) lies in the box, edges included."""
        lon, lat = np.asarray(lonlat, dtype=float).T
        return np.asarray(
            (lon >= self.west) & (lon <= self.east) & (lat >= self.south) & (lat <= self.north),
            dtype=np.bool_,
        )

    def __str__(self) -> str:
        """As ``--bbox`` takes it: south, west, north, east."""
        return f"{self.south:g},{self.west:g},{self.north:g},{self.east:g}"

    @classmethod
    def parse(cls, text: str) -> Box:
        """``S,W,N,E`` degrees (Overpass's order), south below north and west of east.

        Raises:
            ConfigError: Anything else.
        """
        expected = (
            f"Expected `--bbox` to be S,W,N,E in degrees (south < north, west < east), actually: {text!r}"
        )
        try:
            south, west, north, east = (float(part) for part in text.split(","))
        except ValueError:
            raise ConfigError(expected) from None
        if not (-90.0 <= south < north <= 90.0 and -180.0 <= west < east <= 180.0):
            raise ConfigError(expected)
        return cls(west, south, east, north)


def clip_line(points: LonLat, box: Box) -> list[LonLat]:
    """The parts of a polyline (N, 2) inside the box, each of at least two distinct points."""
    clipped = shapely.clip_by_rect(shapely.LineString(points), box.west, box.south, box.east, box.north)
    return [np.asarray(line.coords, dtype=float) for line in _parts(clipped) if line.length > 0.0]


def clip_polygon(rings: Sequence[LonLat], box: Box) -> list[tuple[LonLat, ...]]:
    """A polygon (its exterior ring, then its holes; each closed, (N, 2)) cut to the box.

    Returns:
        Each piece left inside the box as (exterior, *holes), closed rings; none when it lies outside.
    """
    polygon = shapely.Polygon(rings[0], list(rings[1:]))
    clipped = shapely.clip_by_rect(polygon, box.west, box.south, box.east, box.north)
    return [
        (
            np.asarray(piece.exterior.coords, dtype=float),
            *(np.asarray(r.coords, dtype=float) for r in piece.interiors),
        )
        for piece in _parts(clipped)
        if piece.area > 0.0
    ]


def _parts(geometry: shapely.Geometry) -> list[shapely.Geometry]:
    """The single geometries of a clipped one (a cut line or polygon may fall apart into several)."""
    return [part for part in getattr(geometry, "geoms", [geometry]) if not part.is_empty]

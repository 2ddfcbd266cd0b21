"""North-up grids over a world and the rasters `bt_nav.sim.world` draws on them: terrain and GPS zones.

Drawing uses cv2 with 1/16-pixel vertex precision (`SUBPIXEL_BITS`); a raster's size is checked
against `MAX_RASTER_CELLS` before anything is allocated.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from bt_nav.errors import ConfigError

FloatArray = npt.NDArray[np.float64]
SUBPIXEL_BITS = 4  # cv2 drawing with 1/16-pixel vertex precision
MAX_RASTER_CELLS = {"raster_resolution_m": 1 << 26, "gps_resolution_m": 1 << 22}
"""Most cells of the terrain raster (uint8) and of the GPS-quality rasters (five float32 fields),
by the world.yaml field that sets their cell size: 64 MiB and 80 MiB (the shipped worlds: 11 M, 0.1 M)."""


@dataclass(frozen=True, slots=True)
class GridFrame:
    """A north-up grid over a world: cell (row, col) covers east/north metres from its corner.

    Row 0 is the northern edge and column 0 the western edge, as in an image of the map.

    Args:
        east_min_m: East coordinate of the western edge, metres.
        north_max_m: North coordinate of the northern edge, metres.
        resolution_m: Cell size, metres.
        shape: (rows, columns).
    """

    east_min_m: float
    north_max_m: float
    resolution_m: float
    shape: tuple[int, int]

    def cell(
        self, east_m: npt.ArrayLike, north_m: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.bool_]]:
        """Row and column of the cell holding each point, and whether the point is on the grid."""
        col = np.floor((np.asarray(east_m, dtype=float) - self.east_min_m) / self.resolution_m)
        row = np.floor((self.north_max_m - np.asarray(north_m, dtype=float)) / self.resolution_m)
        inside = (row >= 0) & (row < self.shape[0]) & (col >= 0) & (col < self.shape[1])
        rows = np.where(inside, row, 0).astype(np.intp)
        cols = np.where(inside, col, 0).astype(np.intp)
        return rows, cols, inside

    @property
    def metres_to_pixels(self) -> FloatArray:
        """3x3 affine matrix taking homogeneous (east, north, 1) to pixel (x=col, y=row, 1).

        Pixel centres sit at integer coordinates, as cv2 expects.
        """
        inv = 1.0 / self.resolution_m
        return np.array(
            [
                [inv, 0.0, -self.east_min_m * inv - 0.5],
                [0.0, -inv, self.north_max_m * inv - 0.5],
                [0.0, 0.0, 1.0],
            ]
        )

    def polygon_pixels(self, points_en: FloatArray) -> npt.NDArray[np.int32]:
        """East/north vertices (N, 2) as cv2 fixed-point pixel vertices (N, 1, 2)."""
        homog = np.c_[points_en, np.ones(len(points_en))] @ self.metres_to_pixels.T
        scaled = np.round(homog[:, :2] * (1 << SUBPIXEL_BITS))
        return np.asarray(scaled, dtype=np.int32).reshape(-1, 1, 2)


@dataclass(frozen=True, slots=True)
class TerrainRaster:
    """The top-down terrain map: one terrain id (`World.terrain_classes` index) per cell.

    Args:
        ids: Terrain id per cell, uint8, shape ``grid.shape``.
        grid: Where the cells are.
    """

    ids: npt.NDArray[np.uint8]
    grid: GridFrame


class RasterTooLarge(ConfigError):
    """A world's raster would exceed `MAX_RASTER_CELLS`; `field` names the world.yaml cell size.

    The message says why, without the field's name: the world's loader locates it at the field.
    """

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


def _fill_buffered_line(
    image: npt.NDArray[np.uint8], grid: GridFrame, line: FloatArray, half_width_m: float, value: int
) -> None:
    """Set every cell whose centre lies within ``half_width_m`` of a polyline (round joints).

    Distances are computed exactly, segment by segment, over each segment's bounding window.
    """
    res = grid.resolution_m
    for a, b in itertools.pairwise(line):
        lo = np.minimum(a, b) - half_width_m
        hi = np.maximum(a, b) + half_width_m
        c0 = max(math.floor((float(lo[0]) - grid.east_min_m) / res), 0)
        c1 = min(math.floor((float(hi[0]) - grid.east_min_m) / res), grid.shape[1] - 1)
        r0 = max(math.floor((grid.north_max_m - float(hi[1])) / res), 0)
        r1 = min(math.floor((grid.north_max_m - float(lo[1])) / res), grid.shape[0] - 1)
        east = grid.east_min_m + (np.arange(c0, c1 + 1) + 0.5) * res
        north = grid.north_max_m - (np.arange(r0, r1 + 1) + 0.5) * res
        pe, pn = east[None, :] - a[0], north[:, None] - a[1]
        de, dn = b - a
        t = np.clip((pe * de + pn * dn) / max(de * de + dn * dn, 1e-12), 0.0, 1.0)
        inside = np.hypot(pe - t * de, pn - t * dn) <= half_width_m
        image[r0 : r1 + 1, c0 : c1 + 1][inside] = value


def grid_over(bounds_m: tuple[float, float, float, float], resolution_m: float, field: str) -> GridFrame:
    """The grid of `resolution_m` cells covering (east_min, north_min, east_max, north_max) metres.

    Raises:
        RasterTooLarge: It would have more than `MAX_RASTER_CELLS[field]` cells.
    """
    e0, n0, e1, n1 = bounds_m
    rows = max(1, math.ceil((n1 - n0) / resolution_m))
    cols = max(1, math.ceil((e1 - e0) / resolution_m))
    if rows * cols > MAX_RASTER_CELLS[field]:
        raise RasterTooLarge(
            field,
            f"{resolution_m:g} m cells over the world's {e1 - e0:,.0f} x {n1 - n0:,.0f} m"
            f" (east x north) make {cols:,} x {rows:,} cells, more than the {MAX_RASTER_CELLS[field]:,}"
            " allowed: use larger cells",
        )
    return GridFrame(e0, n1, resolution_m, (rows, cols))


def terrain_raster(
    grid: GridFrame,
    default_id: int,
    polygons: Sequence[tuple[tuple[FloatArray, ...], int]],
    sidewalks: Sequence[tuple[FloatArray, float]],
    sidewalk_id: int,
) -> TerrainRaster:
    """The read-only terrain ids: the default, then the areas, then the sidewalks on top.

    Args:
        grid: The cells.
        default_id: The background terrain id.
        polygons: Each area's rings (east/north metres, exterior first) and terrain id.
        sidewalks: Each sidewalk's centre line (east/north metres) and width in metres.
        sidewalk_id: The terrain id of paved ground.
    """
    ids = np.full(grid.shape, default_id, dtype=np.uint8)
    for rings, terrain_id in polygons:
        cv2.fillPoly(
            ids, [grid.polygon_pixels(ring) for ring in rings], terrain_id, cv2.LINE_8, SUBPIXEL_BITS
        )
    for line, width in sidewalks:
        _fill_buffered_line(ids, grid, line, width / 2.0, sidewalk_id)
    ids.setflags(write=False)
    return TerrainRaster(ids, grid)


def zone_weight(grid: GridFrame, rings_en: Sequence[FloatArray], feather_m: float) -> npt.NDArray[np.float32]:
    """How much of a zone applies in each cell: 1 inside, rising from 0 over `feather_m` from its edge."""
    mask = np.zeros(grid.shape, dtype=np.uint8)
    cv2.fillPoly(mask, [grid.polygon_pixels(ring) for ring in rings_en], 1, cv2.LINE_8, SUBPIXEL_BITS)
    if feather_m <= 0.0:
        return mask.astype(np.float32)
    padded = np.pad(mask, 1)  # so the raster's edge does not count as the zone's edge
    depth = cv2.distanceTransform(padded, cv2.DIST_L2, 5)[1:-1, 1:-1] * grid.resolution_m
    return np.asarray(np.clip(depth / feather_m, 0.0, 1.0), dtype=np.float32)

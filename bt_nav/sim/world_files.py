"""Reading a world folder (``world.yaml`` + ``world.geojson``) into validated, located specs.

Both files are read into plain data with a locator and validated by pydantic models, as mission files
are (`bt_nav.missions.located_validation`), so every problem is reported as ``path:line:col: message``
and all problems of a file are reported at once (a `WorldLoadError`). ``world.yaml`` is read like a
mission file (`bt_nav.missions.yaml_source`: size, encoding, nesting and alias limits, no tags);
``world.geojson`` by `bt_nav.sim.world_geojson`. Geometry stays in WGS84 here; `bt_nav.sim.world`
projects it into the world's local frame, so every position must lie within `WORLD_EXTENT_M` of the
frame's reference point.

GeoJSON features (RFC 7946, lon/lat) carry ``properties.kind``:

=========  ===========  ================================================================
kind       geometry     properties
=========  ===========  ================================================================
sidewalk   LineString   ``width_m`` > 0
terrain    Polygon      ``terrain``: a class named in world.yaml
obstacle   Point        ``radius_m`` > 0 (trees, bins)
obstacle   LineString   ``thickness_m`` > 0 (walls, benches)
gps_zone   Polygon      ``sigma_m`` > 0, ``tau_s`` > 0; optional ``white_sigma_m`` >= 0,
                        ``dropout_rate_hz`` >= 0, ``hold_prob`` in [0, 1], ``feather_m`` >= 0
waypoint   Point        ``route``: name, ``index``: integer >= 0 (0-based, contiguous)
=========  ===========  ================================================================

Other properties (``name``, ids added by GIS tools) are allowed and ignored. Every number must be
finite; lengths, times and rates are at most `MAX_QUANTITY`, waypoint indices below 10,000.

A world need not have routes (one imported from a map has none until a route is drawn): then
world.yaml has neither ``default_route`` nor ``starts``, and a mission on it gives its own waypoints and
starts at ``first_waypoint`` or a pose. A world with routes names its ``default_route`` and gives every
route a start pose.

``elevation`` is ``flat`` (a level plane), ``bowl`` (an analytic raised-cosine bowl) or ``grid``: an
elevation file beside world.yaml (``file: elevation.asc``), an ESRI ASCII grid (GDAL's ``AAIGrid``)
in geographic WGS84 lon/lat degrees, read by `read_elevation_grid`.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Annotated, Literal

import numpy as np
import numpy.typing as npt
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from bt_nav.errors import LocatedProblem, SourceLocation, WorldLoadError
from bt_nav.geo import LocalFrame, distance_m
from bt_nav.missions.located_validation import validate_located
from bt_nav.missions.yaml_source import SourceDocument, read_source

WORLD_EXTENT_M = 5_000.0
"""Farthest a world's feature, start or waypoint may lie east-west or north-south of its reference
point, metres: the local frame is exact to millimetres over a park, and the rasters cover the extent."""

# --------------------------------------------------------------------------------------------------
# world.yaml schema

MAX_QUANTITY = 10_000.0
"""Largest value of a world parameter or feature property in metres, seconds, Hz or m/s: twice the
extent, so a typo like 1e300 is an error rather than an overflow in the rasters or the GPS model."""
MAX_TERRAIN_CLASSES = 256
"""Terrain ids are one byte per raster cell."""

Positive = Annotated[float, Field(gt=0.0, le=MAX_QUANTITY)]
NonNegative = Annotated[float, Field(ge=0.0, le=MAX_QUANTITY)]
Elevation = Annotated[float, Field(ge=-MAX_QUANTITY, le=MAX_QUANTITY)]
Fraction = Annotated[float, Field(ge=0.0, le=1.0)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _within_world(info: ValidationInfo, lat_deg: float, lon_deg: float) -> None:
    """Raise when a position lies outside the extent of the world (the validation context's `frame`)."""
    frame = (info.context or {}).get("frame")
    problem = extent_problem(frame, lat_deg, lon_deg) if isinstance(frame, LocalFrame) else None
    if problem:
        raise ValueError(problem)


class FrameSpec(_Strict):
    """Reference point of the local east-north-up frame, degrees."""

    lat0_deg: Annotated[float, Field(ge=-90.0, le=90.0)]
    lon0_deg: Annotated[float, Field(ge=-180.0, le=180.0)]

    def local(self) -> LocalFrame:
        """The local east-north-up frame at this point."""
        return LocalFrame(self.lat0_deg, self.lon0_deg)


class TerrainClassSpec(_Strict):
    """A surface: rolling resistance (Crr), top speed (m/s), turn efficiency, slip and kept speed (0-1)."""

    rolling_resistance: NonNegative
    max_speed_mps: Positive
    turn_efficiency: Fraction
    slip: Annotated[float, Field(ge=0.0, lt=1.0)]
    speed_factor: Annotated[float, Field(gt=0.0, le=1.0)] = 1.0


class FlatElevation(_Strict):
    """A level ground plane at ``base_m`` metres."""

    model: Literal["flat"]
    base_m: Elevation = 0.0


class BowlElevation(_Strict):
    """A raised-cosine bowl ``depth_m`` deep and ``radius_m`` wide, below a rim at ``base_m``."""

    model: Literal["bowl"]
    base_m: Elevation = 0.0
    centre_lat_deg: Annotated[float, Field(ge=-90.0, le=90.0)]
    centre_lon_deg: Annotated[float, Field(ge=-180.0, le=180.0)]
    radius_m: Positive
    depth_m: NonNegative

    @model_validator(mode="after")
    def _in_world(self, info: ValidationInfo) -> BowlElevation:
        _within_world(info, self.centre_lat_deg, self.centre_lon_deg)
        return self


class GridElevation(_Strict):
    """Heights from an elevation grid file (`read_elevation_grid`), relative to the world folder."""

    model: Literal["grid"]
    file: Annotated[str, Field(min_length=1, max_length=255)] = "elevation.asc"

    @field_validator("file")
    @classmethod
    def _inside_folder(cls, file: str) -> str:
        path = PurePosixPath(file)
        if path.is_absolute() or ".." in path.parts or "\\" in file:
            raise ValueError("must be a path inside the world folder, with '/' between folders")
        return file


class GpsDefaultsSpec(_Strict):
    """GPS error outside every zone: per-axis bias sigma (m), its time constant (s), white noise."""

    sigma_m: Positive
    tau_s: Positive
    white_sigma_m: NonNegative
    dropout_rate_hz: NonNegative = 0.0
    hold_prob: Fraction = 0.0


class CompassInterferenceSpec(_Strict):
    """A spot where the compass reads ``deviation_deg`` off, fading to zero at ``radius_m``."""

    name: str = ""
    lat_deg: Annotated[float, Field(ge=-90.0, le=90.0)]
    lon_deg: Annotated[float, Field(ge=-180.0, le=180.0)]
    radius_m: Positive
    deviation_deg: Annotated[float, Field(ge=-180.0, le=180.0)]

    @model_validator(mode="after")
    def _in_world(self, info: ValidationInfo) -> CompassInterferenceSpec:
        _within_world(info, self.lat_deg, self.lon_deg)
        return self


class StartSpec(_Strict):
    """A start pose: WGS84 position (degrees) and heading clockwise from true north (degrees)."""

    lat_deg: Annotated[float, Field(ge=-90.0, le=90.0)]
    lon_deg: Annotated[float, Field(ge=-180.0, le=180.0)]
    heading_deg: Annotated[float, Field(ge=0.0, lt=360.0)]

    @model_validator(mode="after")
    def _in_world(self, info: ValidationInfo) -> StartSpec:
        _within_world(info, self.lat_deg, self.lon_deg)
        return self


class WorldConfig(_Strict):
    """The contents of ``world.yaml``; validate it with the frame in the context (see `read_world_yaml`)."""

    name: str
    title: str = ""
    frame: FrameSpec
    date: dt.date
    raster_resolution_m: Annotated[float, Field(gt=0.0, le=1.0)] = 0.1
    gps_resolution_m: Annotated[float, Field(gt=0.0, le=10.0)] = 1.0
    margin_m: Annotated[float, Field(ge=0.0, le=1_000.0)] = 10.0
    terrain_classes: Annotated[dict[str, TerrainClassSpec], Field(max_length=MAX_TERRAIN_CLASSES)]
    default_terrain: str
    elevation: Annotated[FlatElevation | BowlElevation | GridElevation, Field(discriminator="model")]
    gps: GpsDefaultsSpec
    compass_interference: list[CompassInterferenceSpec] = Field(default_factory=list)
    default_route: str | None = None
    starts: dict[str, StartSpec] = Field(default_factory=dict)

    @field_validator("terrain_classes")
    @classmethod
    def _has_sidewalk(cls, classes: dict[str, TerrainClassSpec]) -> dict[str, TerrainClassSpec]:
        if "sidewalk" not in classes:
            raise ValueError("must define the class 'sidewalk' (paved ground)")
        return classes

    @field_validator("default_terrain")
    @classmethod
    def _known_terrain(cls, name: str, info: ValidationInfo) -> str:
        classes = info.data.get("terrain_classes")
        if classes is not None and name not in classes:
            known = ", ".join(f"'{known}'" for known in classes)
            raise ValueError(f"unknown terrain class '{name}'; known: {known}")
        return name


# --------------------------------------------------------------------------------------------------
# reading


def extent_problem(frame: LocalFrame, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike) -> str | None:
    """Why some of these positions lie outside the world's extent (the farthest one named), or None."""
    east, north = frame.to_enu(lat_deg, lon_deg)
    off = np.maximum(np.abs(np.atleast_1d(east)), np.abs(np.atleast_1d(north)))
    worst = int(np.argmax(off))
    if off[worst] <= WORLD_EXTENT_M:
        return None
    lat, lon = float(np.atleast_1d(lat_deg)[worst]), float(np.atleast_1d(lon_deg)[worst])
    away_km = distance_m(frame.lat0_deg, frame.lon0_deg, lat, lon) / 1000.0
    return (
        f"position (lat {lat:.6f}, lon {lon:.6f}) is {away_km:,.0f} km from the world's reference point;"
        f" a world reaches at most {WORLD_EXTENT_M / 1000:g} km from it"
    )


def read_world_yaml(path: Path) -> tuple[WorldConfig, SourceDocument]:
    """Parse and validate ``world.yaml``.

    Args:
        path: The file.

    Returns:
        The validated config and the document (the location of every key and value).

    Raises:
        WorldLoadError: Unreadable, oversized or malformed YAML, and every schema violation, located.
    """
    doc = read_source(path, str(path), WorldLoadError)
    if not isinstance(doc.data, dict):
        raise WorldLoadError([LocatedProblem(doc.location(()), "expected a mapping of world parameters")])
    problems: list[LocatedProblem] = []
    context = {"frame": _frame(doc.data.get("frame"))}
    config = validate_located(WorldConfig, doc, problems, context=context)
    if config is None:
        raise WorldLoadError(problems)
    return config, doc


def _frame(data: object) -> LocalFrame | None:
    """The world's frame, for the extent checks; None when it is invalid (its own errors report it)."""
    try:
        return FrameSpec.model_validate(data).local()
    except ValidationError:
        return None


# --------------------------------------------------------------------------------------------------
# elevation grids

MAX_GRID_SIDE = 4096
"""Most columns or rows of an elevation grid: a 1 m DEM over 4 km, far more than a park needs."""
MAX_GRID_BYTES = 256 << 20
"""Largest elevation file read: 16 characters per cell of the largest grid."""
_GRID_KEYS = (
    "ncols",
    "nrows",
    "xllcorner",
    "xllcenter",
    "yllcorner",
    "yllcenter",
    "cellsize",
    "nodata_value",
)


@dataclass(frozen=True, slots=True)
class ElevationGrid:
    """An elevation grid in WGS84: heights at cell centres, north row first, on a square lon/lat lattice.

    Args:
        heights: Metres, shape (rows, columns); row 0 is the northernmost.
        west_deg: Longitude of the westernmost column's centres.
        north_deg: Latitude of the northernmost row's centres.
        cellsize_deg: Spacing of the centres, degrees of longitude and of latitude alike.
    """

    heights: npt.NDArray[np.float64]
    west_deg: float
    north_deg: float
    cellsize_deg: float

    def bounds(self) -> tuple[float, float, float, float]:
        """The grid's outer edges (west, south, east, north), degrees: where it claims to hold heights."""
        rows, cols = self.heights.shape
        half = self.cellsize_deg / 2.0
        west, north = self.west_deg - half, self.north_deg + half
        return west, north - rows * self.cellsize_deg, west + cols * self.cellsize_deg, north

    def height_at(self, lon_deg: npt.ArrayLike, lat_deg: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Bilinear interpolation between the four nearest centres; beyond the outer centres, the edge's."""
        rows, cols = self.heights.shape
        col = np.clip((np.asarray(lon_deg, dtype=float) - self.west_deg) / self.cellsize_deg, 0, cols - 1)
        row = np.clip((self.north_deg - np.asarray(lat_deg, dtype=float)) / self.cellsize_deg, 0, rows - 1)
        c0 = np.minimum(np.floor(col).astype(np.intp), cols - 2)
        r0 = np.minimum(np.floor(row).astype(np.intp), rows - 2)
        fc, fr = col - c0, row - r0
        h = self.heights
        top = h[r0, c0] * (1.0 - fc) + h[r0, c0 + 1] * fc
        bottom = h[r0 + 1, c0] * (1.0 - fc) + h[r0 + 1, c0 + 1] * fc
        return np.asarray(top * (1.0 - fr) + bottom * fr, dtype=np.float64)


def read_elevation_grid(path: Path, display: str | None = None) -> ElevationGrid:
    """Read an ESRI ASCII grid (GDAL ``AAIGrid``) of heights in metres over WGS84 lon/lat degrees.

    The header is ``ncols``, ``nrows``, ``xllcorner`` or ``xllcenter``, ``yllcorner`` or ``yllcenter``,
    ``cellsize`` and an optional ``NODATA_value``, one ``key value`` a line (keys in any case); then
    ``nrows`` lines of ``ncols`` numbers, the northernmost row first, as ``gdal_translate -of AAIGrid``
    writes them. Cells must be square (no ``dx``/``dy``), the grid at least 2 x 2 and at most
    `MAX_GRID_SIDE` a side. A NODATA cell is an error rather than guessed at: fill the gaps first
    (``gdal_fillnodata.py``), so the simulator never drives over invented ground.

    Args:
        path: The file.
        display: How messages name the file (default: `path`).

    Returns:
        The grid.

    Raises:
        WorldLoadError: Unreadable, too large or malformed; one ``file:line:column: message``.
    """
    name = str(path) if display is None else display

    def fail(line: int, message: str, column: int = 1) -> WorldLoadError:
        return WorldLoadError([LocatedProblem(SourceLocation(name, line, column), message)])

    try:
        size = path.stat().st_size
        if size > MAX_GRID_BYTES:
            limit = f"at most {MAX_GRID_BYTES >> 20} MiB"
            raise fail(1, f"{size / (1 << 20):,.1f} MiB is more than an elevation grid ({limit}): cut it out")
        raw = path.read_bytes()
    except OSError as error:
        raise fail(1, f"cannot read file: {error.strerror or error}") from None
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError as error:
        raise fail(
            raw.count(b"\n", 0, error.start) + 1, "not an ASCII grid (a byte that is not ASCII)"
        ) from None
    lines = text.splitlines()
    header: dict[str, float] = {}
    number = 0
    while number < len(lines) and lines[number].strip()[:1].isalpha():
        fields = lines[number].split()
        key = fields[0].lower()
        if key not in _GRID_KEYS:
            known = ", ".join(_GRID_KEYS)
            message = f"unknown header key '{fields[0]}'; expected one of {known} (square cells, no dx/dy)"
            raise fail(number + 1, message)
        if key in header:
            raise fail(number + 1, f"'{fields[0]}' given twice")
        try:
            (value,) = (float(field) for field in fields[1:])
        except ValueError:
            raise fail(number + 1, f"expected '{fields[0]} NUMBER'") from None
        if not np.isfinite(value):
            raise fail(number + 1, f"'{fields[0]}' must be a finite number")
        header[key] = value
        number += 1
    first_row = number + 1
    grid_keys = (
        ("ncols",),
        ("nrows",),
        ("xllcorner", "xllcenter"),
        ("yllcorner", "yllcenter"),
        ("cellsize",),
    )
    for keys in grid_keys:
        if sum(key in header for key in keys) != 1:
            raise fail(first_row, f"the header must give exactly one of {' or '.join(keys)}")
    for key in ("ncols", "nrows"):
        if header[key] != int(header[key]) or not 2 <= header[key] <= MAX_GRID_SIDE:
            raise fail(
                first_row, f"{key} must be a whole number from 2 to {MAX_GRID_SIDE}, got {header[key]:g}"
            )
    cols, rows, cell = int(header["ncols"]), int(header["nrows"]), header["cellsize"]
    if not 0.0 < cell <= 1.0:
        raise fail(first_row, f"cellsize must be in (0, 1] degrees (a WGS84 lon/lat grid), got {cell:g}")
    half = 0.0 if "xllcenter" in header else cell / 2.0
    west = header.get("xllcenter", header.get("xllcorner", 0.0)) + half
    south = header.get("yllcenter", header.get("yllcorner", 0.0)) + half
    north = south + (rows - 1) * cell
    edge_w, edge_s, edge_e, edge_n = ElevationGrid(np.zeros((rows, cols)), west, north, cell).bounds()
    if edge_w < -180.0 or edge_e > 180.0 or edge_s < -90.0 or edge_n > 90.0:
        raise fail(first_row, "the grid reaches beyond lon -180..180 or lat -90..90: is it in WGS84 degrees?")
    data = [(line_number, line) for line_number, line in enumerate(lines[number:], first_row) if line.strip()]
    if len(data) != rows:
        where = data[rows][0] if len(data) > rows else (data[-1][0] if data else first_row)
        raise fail(where, f"expected nrows = {rows} rows of heights, found {len(data)}")
    heights = np.empty((rows, cols))
    nodata = header.get("nodata_value")
    for row, (line_number, line) in enumerate(data):
        fields = line.split()
        if len(fields) != cols:
            raise fail(line_number, f"expected ncols = {cols} heights, found {len(fields)}")
        try:
            heights[row] = np.array(fields, dtype=float)
        except ValueError:
            bad = next(index for index, field in enumerate(fields) if not _is_number(field))
            raise fail(line_number, f"not a number: '{fields[bad]}'", _column(line, bad)) from None
        wrong = ~np.isfinite(heights[row]) | (np.abs(heights[row]) > MAX_QUANTITY)
        if nodata is not None:
            wrong |= heights[row] == nodata
        if wrong.any():
            bad = int(np.argmax(wrong))
            message = (
                f"a NODATA cell ({fields[bad]}): fill the gaps first (gdal_fillnodata.py)"
                if nodata is not None and heights[row, bad] == nodata
                else f"height {fields[bad]} is not a finite number of at most {MAX_QUANTITY:g} m"
            )
            raise fail(line_number, message, _column(line, bad))
    heights.setflags(write=False)
    return ElevationGrid(heights, west, north, cell)


def _is_number(field: str) -> bool:
    try:
        float(field)
    except ValueError:
        return False
    return True


def _column(line: str, index: int) -> int:
    """The 1-based column where the `index`-th whitespace-separated field of `line` starts."""
    column = 0
    for _ in range(index + 1):
        while line[column].isspace():
            column += 1
        start = column
        while column < len(line) and not line[column].isspace():
            column += 1
    return start + 1

"""Simulator worlds: a park's geometry and parameters, loaded from data files, queried in metres.

A world is a folder holding ``world.yaml`` (parameters) and ``world.geojson`` (geometry in WGS84);
`bt_nav.sim.world_files` documents both formats. `load_world` projects the geometry into the world's
local east-north-up frame (`bt_nav.geo.LocalFrame`) and rasterises it, so that the queries the
simulator makes every step (`World.terrain_at`, `World.on_sidewalk`, `World.gps_quality_at`) are one
array lookup per point. Every query takes numpy arrays (or scalars) of east/north metres and returns
arrays of the same shape.

The grids and rasters behind the queries are drawn by `bt_nav.sim.world_grid`. The shipped worlds live
in ``bt_nav/worlds/<name>/``; a user adds one by writing such a folder (or importing one from
OpenStreetMap, `bt_nav.sim.osm_import`) and passing its path, or its name with its parent folder listed
in `WORLDS_VARIABLE`.
"""

from __future__ import annotations

import datetime as dt
import itertools
import math
import os
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt

from bt_nav.blackboard.mission import Waypoint
from bt_nav.errors import ConfigError, LocatedProblem, WorldLoadError
from bt_nav.missions.located_validation import field_problem
from bt_nav.missions.yaml_source import SourceDocument
from bt_nav.sim.world_files import (
    BowlElevation,
    ElevationGrid,
    GridElevation,
    WorldConfig,
    extent_problem,
    read_elevation_grid,
    read_world_yaml,
)
from bt_nav.sim.world_geojson import GpsZoneFeature, WorldFeatures, read_world_geojson
from bt_nav.sim.world_grid import (
    SUBPIXEL_BITS,
    FloatArray,
    GridFrame,
    RasterTooLarge,
    TerrainRaster,
    grid_over,
    terrain_raster,
    zone_weight,
)

__all__ = [
    "MAP_MARGIN_M",
    "SUBPIXEL_BITS",
    "WORLDS_VARIABLE",
    "FloatArray",
    "GpsQuality",
    "GridFrame",
    "Pose",
    "TerrainClass",
    "TerrainRaster",
    "World",
    "load_world",
    "world_search_path",
]

WORLDS_VARIABLE = "BT_NAV_WORLDS"
"""Environment variable: folders (separated by `os.pathsep`) searched, in order and before the shipped
worlds, for a world given by name; a world imported with `bt-nav world import` is found there."""
MAP_MARGIN_M = 50.0
"""How far outside a world's mapped area (the box around its features) a mission's waypoints and start may
lie: enough for a waypoint at the edge of a park, too little to drive off the map."""


@dataclass(frozen=True, slots=True)
class TerrainClass:
    """A ground surface and how the robot fares on it.

    Args:
        name: Class name as used in world files (``sidewalk``, ``grass``, ...).
        rolling_resistance: Rolling-resistance coefficient Crr (dimensionless; force = Crr m g).
        max_speed_mps: Top speed on this surface, m/s.
        turn_efficiency: Fraction (0-1) of the commanded yaw rate that a skid-steer base achieves.
        slip: Longitudinal wheel slip, fraction (0-1) of wheel speed lost.
        speed_factor: Fraction (0-1] of the commanded (paved) wheel speed the robot keeps here.
    """

    name: str
    rolling_resistance: float
    max_speed_mps: float
    turn_efficiency: float
    slip: float
    speed_factor: float = 1.0


@dataclass(frozen=True, slots=True)
class Pose:
    """A planar pose in a world's local frame.

    Args:
        east_m: East of the frame's reference point, metres.
        north_m: North of the frame's reference point, metres.
        heading_deg: Heading clockwise from true north, degrees in [0, 360).
    """

    east_m: float
    north_m: float
    heading_deg: float


@dataclass(frozen=True, slots=True)
class GpsQuality:
    """GPS error parameters at a set of points (arrays of the query's shape).

    Args:
        sigma_m: Standard deviation of the first-order Gauss-Markov error, per axis (east and north
            each), metres; the horizontal RMS error is ``sqrt(2) * sigma_m``.
        tau_s: Time constant of that Gauss-Markov error, seconds.
        white_sigma_m: Standard deviation of the white noise added to each fix, per axis, metres.
        dropout_rate_hz: Rate at which fixes stop arriving (a Poisson rate), per second.
        hold_prob: Probability that a fix repeats the previous one instead of a new measurement.
    """

    sigma_m: FloatArray
    tau_s: FloatArray
    white_sigma_m: FloatArray
    dropout_rate_hz: FloatArray
    hold_prob: FloatArray


_GPS_FIELDS = ("sigma_m", "tau_s", "white_sigma_m", "dropout_rate_hz", "hold_prob")


@dataclass(frozen=True, slots=True)
class _CompassZone:
    east_m: float
    north_m: float
    radius_m: float
    deviation_deg: float


class World:
    """A park: routes, start poses, terrain, elevation, GPS quality, obstacles and sidewalks.

    Built by `load_world`; all geometry is in metres of the local frame ``frame`` (east, north).

    Args:
        config: The validated ``world.yaml``.
        features: The checked ``world.geojson`` features.
        elevation_grid: The heights of an ``elevation: grid`` world (its file, read by
            `bt_nav.sim.world_files.read_elevation_grid`); None for the analytic models.

    Raises:
        ValueError: A ``grid`` world without its grid.

    Attributes:
        name: World name.
        title: Human-readable name.
        frame: The local east-north-up frame tied to WGS84.
        date: Date for magnetic declination.
        routes: Waypoint routes by name (waypoints named ``WP1``, ``WP2``, ...).
        starts: Start pose per route.
        default_route: Name of the route a mission uses unless told otherwise (None: the world has no routes).
        terrain_classes: Terrain classes; a class's index is its terrain id.
        sidewalk_id: Terrain id of paved ground (class ``sidewalk``).
        default_terrain_id: Terrain id of the background (and of everywhere off the raster).
        obstacle_circles: (K, 3) array: east_m, north_m, radius_m.
        obstacle_segments: (L, 5) array: east1_m, north1_m, east2_m, north2_m, half_thickness_m.
        sidewalk_polylines: Sidewalk centre lines, each (N, 2) east/north metres.
        sidewalk_widths_m: Width of each sidewalk, metres.
        mapped_box_m: (east_min, north_min, east_max, north_max) of the features, routes and starts, metres.
        bounds_m: (east_min, north_min, east_max, north_max) of the raster: the mapped box and the margin.
        raster: The terrain raster behind `terrain_at` and `on_sidewalk`.
    """

    def __init__(
        self, config: WorldConfig, features: WorldFeatures, elevation_grid: ElevationGrid | None = None
    ) -> None:
        self.name = config.name
        self.title = config.title or config.name
        self.frame = config.frame.local()
        self.date: dt.date = config.date
        self.terrain_classes = tuple(
            TerrainClass(
                name, c.rolling_resistance, c.max_speed_mps, c.turn_efficiency, c.slip, c.speed_factor
            )
            for name, c in config.terrain_classes.items()
        )
        names = [c.name for c in self.terrain_classes]
        self.sidewalk_id = names.index("sidewalk")
        self.default_terrain_id = names.index(config.default_terrain)
        self.routes = {
            name: tuple(Waypoint(wp.lat_deg, wp.lon_deg, f"WP{wp.index + 1}") for wp in points)
            for name, points in features.routes.items()
        }
        self.default_route = config.default_route
        self.starts = {
            name: self.pose_at(s.lat_deg, s.lon_deg, s.heading_deg) for name, s in config.starts.items()
        }
        self.sidewalk_polylines = tuple(self._enu(s.lonlat) for s in features.sidewalks)
        self.sidewalk_widths_m = tuple(s.width_m for s in features.sidewalks)
        self.obstacle_circles = _frozen(
            np.array(
                [[*self._enu(c.lonlat[None, :])[0], c.radius_m] for c in features.circles],
                dtype=float,
            ).reshape(-1, 3)
        )
        self.obstacle_segments = _frozen(self._segments(features))
        self._terrain_polygons = [
            (tuple(self._enu(ring) for ring in t.rings), names.index(t.terrain)) for t in features.terrain
        ]
        self.mapped_box_m = self._mapped_box(features)
        e0, n0, e1, n1 = self.mapped_box_m
        margin_m = config.margin_m
        self.bounds_m = (e0 - margin_m, n0 - margin_m, e1 + margin_m, n1 + margin_m)
        for field, resolution_m in (
            ("raster_resolution_m", config.raster_resolution_m),
            ("gps_resolution_m", config.gps_resolution_m),
        ):
            self._grid(resolution_m, field)  # checks every raster's size before any is drawn
        self.raster = self._rasterise(config.raster_resolution_m)
        self._elevation = config.elevation
        if isinstance(config.elevation, GridElevation) and elevation_grid is None:
            raise ValueError(f"world '{self.name}' has elevation model 'grid' but no grid was given")
        self._elevation_grid = elevation_grid
        self._bowl_centre = (
            self.pose_at(config.elevation.centre_lat_deg, config.elevation.centre_lon_deg, 0.0)
            if isinstance(config.elevation, BowlElevation)
            else None
        )
        self._gps_grid, self._gps_fields, self._gps_defaults = self._gps_rasters(config, features.gps_zones)
        self._compass_zones = tuple(
            _CompassZone(p.east_m, p.north_m, z.radius_m, z.deviation_deg)
            for z in config.compass_interference
            for p in (self.pose_at(z.lat_deg, z.lon_deg, 0.0),)
        )

    # ----------------------------------------------------------------------------------------------
    # construction

    def _enu(self, lonlat: FloatArray) -> FloatArray:
        east, north = self.frame.to_enu(lonlat[:, 1], lonlat[:, 0])
        return _frozen(np.stack([east, north], axis=1))

    def pose_at(self, lat_deg: float, lon_deg: float, heading_deg: float) -> Pose:
        """A WGS84 position and heading as a pose in this world's frame."""
        east, north = self.frame.to_enu(lat_deg, lon_deg)
        return Pose(float(east), float(north), heading_deg)

    def _segments(self, features: WorldFeatures) -> FloatArray:
        rows = []
        for wall in features.walls:
            points = self._enu(wall.lonlat)
            for a, b in itertools.pairwise(points):
                rows.append([a[0], a[1], b[0], b[1], wall.thickness_m / 2.0])
        return np.array(rows, dtype=float).reshape(-1, 5)

    def _mapped_box(self, features: WorldFeatures) -> tuple[float, float, float, float]:
        """The box around every feature, route and start pose: the area the world maps."""
        clouds = [*self.sidewalk_polylines, self.obstacle_circles[:, :2]]
        clouds += [ring for rings, _ in self._terrain_polygons for ring in rings]
        clouds += [self._enu(ring) for z in features.gps_zones for ring in z.rings]
        clouds += [np.array([[p.east_m, p.north_m]]) for p in self.starts.values()]
        clouds.append(self.obstacle_segments[:, :4].reshape(-1, 2))
        for route in self.routes.values():
            east, north = self.frame.to_enu([w.lat_deg for w in route], [w.lon_deg for w in route])
            clouds.append(np.stack([east, north], axis=1))
        points = np.concatenate([c for c in clouds if len(c)])
        lo, hi = points.min(axis=0), points.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def _grid(self, resolution_m: float, field: str) -> GridFrame:
        return grid_over(self.bounds_m, resolution_m, field)

    def _rasterise(self, resolution_m: float) -> TerrainRaster:
        grid = self._grid(resolution_m, "raster_resolution_m")
        sidewalks = list(zip(self.sidewalk_polylines, self.sidewalk_widths_m, strict=True))
        return terrain_raster(
            grid, self.default_terrain_id, self._terrain_polygons, sidewalks, self.sidewalk_id
        )

    def _gps_rasters(
        self, config: WorldConfig, zones: list[GpsZoneFeature]
    ) -> tuple[GridFrame, dict[str, npt.NDArray[np.float32]], dict[str, float]]:
        grid = self._grid(config.gps_resolution_m, "gps_resolution_m")
        defaults = {name: float(getattr(config.gps, name)) for name in _GPS_FIELDS}
        fields = {name: np.full(grid.shape, v, dtype=np.float32) for name, v in defaults.items()}
        for zone in zones:
            weight = zone_weight(grid, [self._enu(ring) for ring in zone.rings], zone.feather_m)
            for name in _GPS_FIELDS:
                value = getattr(zone, name)
                target = defaults[name] if value is None else float(value)
                blended = defaults[name] + weight * (target - defaults[name])
                np.maximum(fields[name], blended, out=fields[name])
        for array in fields.values():
            array.setflags(write=False)
        return grid, fields, defaults

    # ----------------------------------------------------------------------------------------------
    # queries

    def extent_problem(self, lat_deg: float, lon_deg: float) -> str | None:
        """Why a position (a mission's waypoint or start) lies outside this world's mapped area, or None.

        The mapped area is `mapped_box_m` and `MAP_MARGIN_M` around it: beyond it the world has no paths,
        obstacles or GPS zones, and a robot sent there drives off the map until the time limit.
        """
        far = extent_problem(self.frame, lat_deg, lon_deg)  # so far off that the frame's metres mislead
        if far is not None:
            return far
        east, north = (float(v) for v in self.frame.to_enu(lat_deg, lon_deg))
        e0, n0, e1, n1 = self.mapped_box_m
        outside_m = math.hypot(max(e0 - east, 0.0, east - e1), max(n0 - north, 0.0, north - n1))
        if outside_m <= MAP_MARGIN_M:
            return None
        return (
            f"position (lat {lat_deg:.6f}, lon {lon_deg:.6f}) is {outside_m:,.0f} m outside the area"
            f" world '{self.name}' maps (the box around its features); it may lie at most"
            f" {MAP_MARGIN_M:g} m outside"
        )

    def terrain_at(self, east_m: npt.ArrayLike, north_m: npt.ArrayLike) -> npt.NDArray[np.int_]:
        """Terrain id (index into `terrain_classes`) at each point; the default class off the map."""
        rows, cols, inside = self.raster.grid.cell(east_m, north_m)
        ids = self.raster.ids[rows, cols].astype(np.int_)
        return np.where(inside, ids, self.default_terrain_id)

    def on_sidewalk(self, east_m: npt.ArrayLike, north_m: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """True where the ground is paved (terrain class ``sidewalk``)."""
        return np.asarray(self.terrain_at(east_m, north_m) == self.sidewalk_id, dtype=np.bool_)

    def elevation_at(self, east_m: npt.ArrayLike, north_m: npt.ArrayLike) -> FloatArray:
        """Ground elevation at each point, metres (above sea level, as the world file sets it).

        A ``grid`` world interpolates its elevation file bilinearly in lon/lat and, off the grid, takes the
        height at the nearest edge, so the ground stays continuous wherever the robot goes.
        """
        east = np.asarray(east_m, dtype=float)
        north = np.asarray(north_m, dtype=float)
        if isinstance(self._elevation, GridElevation):
            assert self._elevation_grid is not None, "__init__ requires the grid of a grid world"
            lat, lon = self.frame.to_geodetic(east, north)
            return self._elevation_grid.height_at(lon, lat)
        base = np.full(np.broadcast(east, north).shape, self._elevation.base_m)
        if not isinstance(self._elevation, BowlElevation) or self._bowl_centre is None:
            return base
        r = np.hypot(east - self._bowl_centre.east_m, north - self._bowl_centre.north_m)
        rel = np.minimum(r / self._elevation.radius_m, 1.0)
        return base - self._elevation.depth_m * 0.5 * (1.0 + np.cos(np.pi * rel))

    def gps_quality_at(self, east_m: npt.ArrayLike, north_m: npt.ArrayLike) -> GpsQuality:
        """GPS error parameters at each point: zones blended over the world's open-sky defaults.

        Overlapping zones combine by taking the larger (worse) value of each parameter.
        """
        rows, cols, inside = self._gps_grid.cell(east_m, north_m)
        values = {
            name: np.where(inside, self._gps_fields[name][rows, cols], self._gps_defaults[name]).astype(
                np.float64
            )
            for name in _GPS_FIELDS
        }
        return GpsQuality(**values)

    def magnetic_interference_deg_at(self, east_m: npt.ArrayLike, north_m: npt.ArrayLike) -> FloatArray:
        """Local compass deviation at each point, degrees (added to the true magnetic heading).

        Each interference spot contributes ``deviation * (1 - (r/R)^2)^2`` within its radius R.
        """
        east = np.asarray(east_m, dtype=float)
        north = np.asarray(north_m, dtype=float)
        total = np.zeros(np.broadcast(east, north).shape)
        for zone in self._compass_zones:
            rel2 = ((east - zone.east_m) ** 2 + (north - zone.north_m) ** 2) / zone.radius_m**2
            total += zone.deviation_deg * np.clip(1.0 - rel2, 0.0, None) ** 2
        return total


def _frozen(array: FloatArray) -> FloatArray:
    array.setflags(write=False)
    return array


# --------------------------------------------------------------------------------------------------
# loading


def _world_folder(name_or_path: str | Path) -> Path:
    try:
        return _find_world_folder(name_or_path)
    except (OSError, ValueError) as error:  # a name too long for the file system, a NUL byte
        reason = getattr(error, "strerror", None) or error
        raise ConfigError(f"world '{name_or_path}': not a usable folder name ({reason})") from None


def world_search_path() -> list[Path]:
    """Folders whose sub-folders are worlds found by name: `WORLDS_VARIABLE`'s in order, then the shipped."""
    listed = os.environ.get(WORLDS_VARIABLE, "").split(os.pathsep)
    return [*(Path(folder) for folder in listed if folder), Path(str(resources.files("bt_nav") / "worlds"))]


def _find_world_folder(name_or_path: str | Path) -> Path:
    path = Path(name_or_path)
    if isinstance(name_or_path, str) and path.name == name_or_path and not path.exists():
        folders = world_search_path()
        found = next((folder / name_or_path for folder in folders if (folder / name_or_path).is_dir()), None)
        if found is None:
            names = {p.name for folder in folders if folder.is_dir() for p in folder.iterdir() if p.is_dir()}
            raise ConfigError(f"unknown world '{name_or_path}'; known: {', '.join(sorted(names))}")
        path = found
    if not path.is_dir():
        raise ConfigError(f"Expected a world folder, actually: '{path}'")
    return path.resolve()


def load_world(name_or_path: str | Path) -> World:
    """Load a world by name (a folder in one of `world_search_path`'s folders) or from a folder path.

    Loaded worlds are cached by resolved folder, so repeated loads are free; a `World` is read-only.

    Args:
        name_or_path: A world's name (a shipped one, ``encinitas``, ``aldrich``, or one in a folder that
            `WORLDS_VARIABLE` lists), or a folder holding ``world.yaml`` and ``world.geojson`` (a bare
            name that is also a folder of the working directory is that folder).

    Returns:
        The world.

    Raises:
        ConfigError: No such world or folder, or a file missing from it.
        WorldLoadError: The files are malformed or inconsistent; one located problem per fault.
    """
    return _load_folder(_world_folder(name_or_path))


@lru_cache(maxsize=8)
def _load_folder(folder: Path) -> World:
    yaml_path, geojson_path = folder / "world.yaml", folder / "world.geojson"
    missing = [p.name for p in (yaml_path, geojson_path) if not p.is_file()]
    if missing:
        raise ConfigError(f"Expected '{folder}' to hold world.yaml and world.geojson, missing: {missing}")
    config, doc = read_world_yaml(yaml_path)
    features = read_world_geojson(geojson_path, tuple(config.terrain_classes), config.frame)
    _check_routes(config, doc, features)
    grid = _elevation_grid(config, doc, folder)
    try:
        return World(config, features, grid)
    except RasterTooLarge as error:
        raise WorldLoadError([field_problem(doc, (error.field,), str(error))]) from None


def _elevation_grid(config: WorldConfig, doc: SourceDocument, folder: Path) -> ElevationGrid | None:
    """The elevation file a ``grid`` world names (None for the analytic models); a missing one is located."""
    if not isinstance(config.elevation, GridElevation):
        return None
    path = folder / config.elevation.file
    if not path.is_file():
        message = f"no elevation file '{config.elevation.file}' in the world folder {folder}"
        raise WorldLoadError([field_problem(doc, ("elevation", "file"), message)])
    return read_elevation_grid(path)


def _check_routes(config: WorldConfig, doc: SourceDocument, features: WorldFeatures) -> None:
    """world.yaml's routes must be the routes of world.geojson's waypoints (a check across the files)."""
    problems: list[LocatedProblem] = []
    known = ", ".join(f"'{r}'" for r in features.routes) or "none (no waypoint features)"
    if config.default_route is None and features.routes:
        message = f"missing: the world has routes ({known}); name the one missions take by default"
        problems.append(field_problem(doc, ("default_route",), message))
    elif config.default_route is not None and config.default_route not in features.routes:
        message = f"unknown route '{config.default_route}'; known: {known}"
        problems.append(field_problem(doc, ("default_route",), message))
    for name in config.starts:
        if name not in features.routes:
            message = f"unknown route '{name}'; known: {known}"
            problems.append(field_problem(doc, ("starts", name), message, key=True))
    for name in features.routes:
        if name not in config.starts:
            message = f"missing a start pose for route '{name}'"
            problems.append(field_problem(doc, ("starts",), message, key=True))
    if problems:
        raise WorldLoadError(problems)

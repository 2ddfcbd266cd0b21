"""Writing a world folder (``world.yaml`` + ``world.geojson``) from a map's features, GPS zones derived.

The folder loads like the shipped worlds (`bt_nav.sim.world.load_world`). ``world.yaml`` gets the
shipped worlds' terrain classes and open-sky GPS, each value commented with its source or marked
assumed, a reference point at the middle of the features, no routes and no start poses (a mission on
the world brings its own waypoints, `bt_nav.sim.gpx_route`). ``world.geojson`` gets the features, each
naming its OSM object and where its size came from; the GPS zones are then derived from its trees and
buildings by `bt_nav.sim.gps_geometry`, the rules the shipped worlds' zones come from. Output is
deterministic: features in OSM-id order (terrain largest first, so smaller areas paint over larger
ones), coordinates to 7 decimals (about a centimetre), sizes to the millimetre. An elevation file
(``--dem``) is checked to cover the features and copied byte for byte as ``elevation.asc``.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bt_nav.errors import ConfigError
from bt_nav.geo import LocalFrame
from bt_nav.sim.box_clip import LonLat
from bt_nav.sim.gps_geometry import derive_zones, write_features
from bt_nav.sim.osm_import import MapExtract, MapFeature
from bt_nav.sim.world_files import read_elevation_grid
from bt_nav.sim.world_grid import MAX_RASTER_CELLS, RasterTooLarge, grid_over

RASTER_RESOLUTION_M = 0.1
"""Terrain raster cell, as the shipped worlds' (world.yaml's comment says why)."""
MARGIN_M = 15.0
"""Background drawn beyond the outermost feature, as Encinitas'."""
WORLD_FILES = ("world.yaml", "world.geojson")
ELEVATION_FILE = "elevation.asc"
"""Where in the world folder an imported elevation file goes."""

_WORLD_YAML = """\
# {name}: imported by `bt-nav world import` from {source}: OpenStreetMap data,
# (c) OpenStreetMap contributors, ODbL 1.0 (openstreetmap.org/copyright).
# Geometry (sidewalks, terrain areas, obstacles, GPS zones) is in world.geojson beside this file; each
# feature names the OSM object it came from (`osm`) and where its size came from (`source`). The tag
# rules and their defaults are in bt_nav/sim/osm_tags.py. Edit both files freely: importing again
# replaces them. Each value below says where it comes from, or that it is assumed.
name: {name}
title: {name}

# Local east-north-up frame: tangent point at the middle of the imported features.
frame:
  lat0_deg: {lat0:.6f}
  lon0_deg: {lon0:.6f}

# Date for magnetic declination (assumed: inside WMM2025's life, 2025-2030; give your runs' date).
date: 2025-06-01

# Top-down raster cell: a 160x120 camera sees ~2-3 cm/px at 1 m, 0.1 m is a compromise.
raster_resolution_m: {resolution}
# GPS-quality field cell: zones vary over tens of metres.
gps_resolution_m: 1.0
# Background terrain drawn this far beyond the outermost feature (as Encinitas).
margin_m: {margin}

# Assumed: ground that no OSM area covers is a park's mown turf.
default_terrain: grass

# Terrain classes, as the shipped worlds': OSM areas map onto them by their surface, landuse, leisure and
# natural tags (bt_nav/sim/osm_tags.py). rolling_resistance: dimensionless coefficient Crr (force =
# Crr * m * g). max_speed_mps: top speed the robot reaches on the surface. turn_efficiency: fraction of
# the commanded yaw rate a skid-steer base achieves. slip: longitudinal wheel slip, fraction of wheel
# speed lost. speed_factor: fraction of the paved speed kept; the robot's calibrated surface_loss_scale
# (bt_nav/worlds/robot.yaml) multiplies each surface's loss 1 - speed_factor.
terrain_classes:
  sidewalk:
    # Rubber tyres on concrete: 0.010-0.020 (Gillespie, Fundamentals of Vehicle Dynamics, 1992).
    rolling_resistance: 0.015
    # Assumed: the RC base at "fast" throttle (1700 us) on smooth paving.
    max_speed_mps: 1.5
    # Assumed: little scrub resistance on hard, smooth ground.
    turn_efficiency: 0.9
    # Assumed: a few percent on dry concrete.
    slip: 0.02
    # Paved ground: the pulse's full speed (the calibrated speed_scale is measured here).
    speed_factor: 1.0
  grass:
    # Small wheels on mown turf: published range ~0.05-0.10 (e.g. Wong, Theory of Ground Vehicles);
    # the value is assumed within it.
    rolling_resistance: 0.08
    # Assumed: turf drag and bumps slow the base by about a third.
    max_speed_mps: 1.0
    # Assumed: skid-steer scrub on grass roughly halves the achieved yaw rate.
    turn_efficiency: 0.55
    # Assumed: Wong reports ~5-15 % slip for wheels on firm soil under moderate pull.
    slip: 0.08
    # Assumed: turf drag and bumps on 120 mm wheels; 5x the paved rolling resistance.
    speed_factor: 0.75
  rough:
    # Loose mulch, gravel, dirt: ~0.1-0.3 for loose soil or sand (Wong); the value is assumed.
    rolling_resistance: 0.15
    max_speed_mps: 0.7  # assumed
    turn_efficiency: 0.45  # assumed
    slip: 0.15  # assumed
    # Assumed: loose ground, 10x the paved rolling resistance.
    speed_factor: 0.55

{elevation}
# Open-sky smartphone GPS, as the shipped worlds'. sigma_m is the standard deviation of the slowly
# varying (Gauss-Markov) error per axis, so the horizontal RMS error is sqrt(2) * sigma_m. Zones of
# worse GPS under trees and beside buildings are derived into world.geojson (bt_nav/sim/gps_geometry.py).
gps:
  # van Diggelen & Enge 2015 (ION GNSS+): ~4.9 m 95 % horizontal in open sky; 4.9 / 2.45 = 2.0 m per axis.
  sigma_m: 2.0
  # Assumed: open-sky phone errors decorrelate over tens of seconds (satellite geometry, multipath).
  tau_s: 30.0
  # Assumed: phone fixes are Kalman-filtered, so fix-to-fix jitter is small next to the bias.
  white_sigma_m: 0.5
  # Assumed: no outages under open sky.
  dropout_rate_hz: 0.0
  # Assumed: a phone occasionally repeats the previous fix.
  hold_prob: 0.02

# No compass_interference: OpenStreetMap maps no magnetic disturbances (add spots by hand, each
# {{name, lat_deg, lon_deg, radius_m, deviation_deg}}).

# No routes, so no default_route and no starts: a mission on this world gives its own waypoints
# (`bt-nav world route --from-gpx TRACK.gpx --world <this folder> --out MISSION.yaml` draws them on
# these sidewalks) and starts at `first_waypoint` or at a pose {{lat_deg, lon_deg, heading_deg}}.
"""


_FLAT_ELEVATION = """\
# OpenStreetMap holds no ground heights: a level ground plane.
elevation:
  model: flat
  # Assumed: the simulator acts on height differences (grade), never on the datum.
  base_m: 0.0
"""

_GRID_ELEVATION = """\
# Ground heights from {source} (given with --dem), copied byte for byte beside this file as
# {file}: an ESRI ASCII grid in WGS84 lon/lat degrees, heights in metres. The simulator
# interpolates it bilinearly and, beyond its edges, keeps the edge's height; grade slows the robot
# and costs energy.
elevation:
  model: grid
  file: {file}
"""


@dataclass(frozen=True, slots=True)
class WorldSummary:
    """What `write_world` wrote: counts by kind and the mapped box's size, metres east x north."""

    sidewalks: int
    sidewalk_length_m: float
    terrain: int
    obstacles: int
    gps_zones: int
    size_m: tuple[float, float]


def write_world(
    extract: MapExtract, folder: Path, name: str, map_file: Path, dem: Path | None = None
) -> WorldSummary:
    """Write `extract` as the world folder `folder` (created if need be), named `name`.

    Both files are made in a scratch folder and copied into `folder` only once they hold, with the
    derived GPS zones, a world its rasters can cover, so a refused map leaves `folder` as it was.

    Args:
        extract: The map's features (`bt_nav.sim.osm_import.read_osm`).
        folder: The world folder; its world.yaml and world.geojson are replaced.
        name: The world's name.
        map_file: The map file (its name goes into world.yaml's header, its path into messages).
        dem: An elevation file (`bt_nav.sim.world_files.read_elevation_grid`) covering the features, or
            None for level ground.

    Returns:
        What was written.

    Raises:
        ConfigError: The features (or the GPS zones around them) span more than one world's rasters hold
            (the message names `map_file`), or `dem` does not cover the features (it names `dem`).
        WorldLoadError: `dem` is unreadable or malformed; located in it.
        OSError: `folder` cannot be written.
    """
    frame = _frame(extract.features)
    size_m = _check_extent(_all_points(extract.features), frame, map_file)
    terrain = sorted(
        (f for f in extract.features if f.kind == "terrain"),
        key=lambda f: (-round(_area_m2(f.geometry[0], frame), 1), f.order),
    )
    others = [f for f in extract.features if f.kind != "terrain"]
    elevation = _FLAT_ELEVATION
    files: tuple[str, ...] = WORLD_FILES
    if dem is not None:
        dem_bytes = _checked_dem(dem, _all_points(extract.features))
        elevation = _GRID_ELEVATION.format(source=dem.name, file=ELEVATION_FILE)
        files = (*WORLD_FILES, ELEVATION_FILE)
    text = _WORLD_YAML.format(
        name=name, source=map_file.name, lat0=frame.lat0_deg, lon0=frame.lon0_deg,
        resolution=RASTER_RESOLUTION_M, margin=MARGIN_M, elevation=elevation,
    )  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="bt-nav-world-") as scratch:
        draft = Path(scratch)
        (draft / "world.yaml").write_text(text, encoding="utf-8")
        if dem is not None:
            (draft / ELEVATION_FILE).write_bytes(dem_bytes)
        features = [_geojson(f) for f in [*terrain, *others]]
        write_features(draft / "world.geojson", features)
        zones = derive_zones(draft)
        zone_points = [point for zone in zones for ring in zone["geometry"]["coordinates"] for point in ring]
        _check_extent(np.concatenate([_all_points(extract.features), np.array(zone_points).reshape(-1, 2)]),
                      frame, map_file)  # fmt: skip
        write_features(draft / "world.geojson", features + zones)
        folder.mkdir(parents=True, exist_ok=True)
        for file in files:
            (folder / file).write_bytes((draft / file).read_bytes())
    sidewalks = [f for f in extract.features if f.kind == "sidewalk"]
    return WorldSummary(
        sidewalks=len(sidewalks),
        sidewalk_length_m=sum(_length_m(f.geometry[0], frame) for f in sidewalks),
        terrain=len(terrain),
        obstacles=sum(f.kind in ("circle", "wall") for f in extract.features),
        gps_zones=len(zones),
        size_m=size_m,
    )


def _checked_dem(dem: Path, points: LonLat) -> bytes:
    """The bytes of an elevation file that parses and whose grid covers the lon/lat `points`."""
    grid = read_elevation_grid(dem)
    west, south, east, north = grid.bounds()
    (lon0, lat0), (lon1, lat1) = points.min(axis=0), points.max(axis=0)
    if lon0 < west or lat0 < south or lon1 > east or lat1 > north:
        raise ConfigError(
            f"{dem}: the elevation grid covers lon {west:.6f} to {east:.6f}, lat {south:.6f} to {north:.6f};"
            f" the map's features span lon {lon0:.6f} to {lon1:.6f}, lat {lat0:.6f} to {lat1:.6f}: give a"
            " grid over the whole park (in WGS84 degrees)"
        )
    try:
        return dem.read_bytes()
    except OSError as error:
        raise ConfigError(f"{dem}: cannot read file: {error.strerror or error}") from None


def _all_points(features: tuple[MapFeature, ...]) -> LonLat:
    return np.concatenate([ring for f in features for ring in f.geometry])


def _frame(features: tuple[MapFeature, ...]) -> LocalFrame:
    """The frame at the middle of the features' lon/lat box, to a micro-degree (about 0.1 m)."""
    points = _all_points(features)
    lon, lat = (points.min(axis=0) + points.max(axis=0)) / 2.0
    return LocalFrame(round(float(lat), 6), round(float(lon), 6))


def _check_extent(points: LonLat, frame: LocalFrame, map_file: Path) -> tuple[float, float]:
    """The box of lon/lat points in metres (east x north); an error where a world's rasters cannot hold it."""
    east, north = frame.to_enu(points[:, 1], points[:, 0])
    e0, e1, n0, n1 = float(east.min()), float(east.max()), float(north.min()), float(north.max())
    bounds = (e0 - MARGIN_M, n0 - MARGIN_M, e1 + MARGIN_M, n1 + MARGIN_M)
    try:
        grid_over(bounds, RASTER_RESOLUTION_M, "raster_resolution_m")
    except RasterTooLarge:
        side_m = math.sqrt(MAX_RASTER_CELLS["raster_resolution_m"]) * RASTER_RESOLUTION_M - 2 * MARGIN_M
        raise ConfigError(
            f"{map_file}: the map's features and their GPS zones span {e1 - e0:,.0f} x {n1 - n0:,.0f} m"
            f" (east x north); a world's {RASTER_RESOLUTION_M:g} m terrain raster holds about {side_m:,.0f} x"
            f" {side_m:,.0f} m: cut the park out with --bbox S,W,N,E"
        ) from None
    return e1 - e0, n1 - n0


def _enu(lonlat: LonLat, frame: LocalFrame) -> tuple[Any, Any]:
    return frame.to_enu(lonlat[:, 1], lonlat[:, 0])


def _area_m2(ring: LonLat, frame: LocalFrame) -> float:
    east, north = _enu(ring, frame)
    return 0.5 * abs(float(np.sum(east[:-1] * north[1:] - east[1:] * north[:-1])))


def _length_m(line: LonLat, frame: LocalFrame) -> float:
    east, north = _enu(line, frame)
    return float(np.sum(np.hypot(np.diff(east), np.diff(north))))


def _coordinates(lonlat: LonLat) -> list[list[float]]:
    return [[round(float(lon), 7), round(float(lat), 7)] for lon, lat in lonlat]


def _geojson(feature: MapFeature) -> dict[str, Any]:
    """The GeoJSON feature (`bt_nav.sim.world_files`' kinds) of one map feature."""
    if feature.kind == "terrain":
        props: dict[str, Any] = {"kind": "terrain", "name": feature.name, "terrain": feature.terrain}
        rings = [_coordinates(ring) for ring in feature.geometry]
        return _feature(props, feature.osm, {"type": "Polygon", "coordinates": rings})
    assert feature.size is not None, "every feature but terrain has a size"
    kind, field = _SIZED[feature.kind]
    props = {"kind": kind, "name": feature.name, field: round(feature.size.metres, 3)}
    props["source"] = feature.size.source
    points = _coordinates(feature.geometry[0])
    if feature.kind == "circle":
        return _feature(props, feature.osm, {"type": "Point", "coordinates": points[0]})
    return _feature(props, feature.osm, {"type": "LineString", "coordinates": points})


_SIZED = {
    "sidewalk": ("sidewalk", "width_m"),
    "circle": ("obstacle", "radius_m"),
    "wall": ("obstacle", "thickness_m"),
}
"""The GeoJSON kind and size property of each sized kind of map feature."""


def _feature(props: dict[str, Any], osm: str, geometry: dict[str, Any]) -> dict[str, Any]:
    return {"type": "Feature", "properties": {**props, "osm": osm}, "geometry": geometry}

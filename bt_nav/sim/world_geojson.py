"""Reading ``world.geojson``: RFC 7946 features (lon/lat) validated by pydantic models, sorted by kind.

The feature kinds and their properties are tabled in `bt_nav.sim.world_files`. The file is parsed by
`bt_nav.sim.located_json` and validated like world.yaml and mission files, so a problem reads
``world.geojson:10:67: 'features[4].properties.width_m': Input should be greater than 0, actually: -2.0``.
Every position must lie within `WORLD_EXTENT_M` of the world's reference point (checked against the
frame passed in the validation context), so a stray feature cannot make the rasters that
`bt_nav.sim.world` draws over the world's extent arbitrarily large.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from bt_nav.errors import LocatedProblem, WorldLoadError
from bt_nav.geo import LocalFrame
from bt_nav.missions.located_validation import LocatedDocument, field_problem, validate_located
from bt_nav.sim.located_json import read_json
from bt_nav.sim.world_files import FrameSpec, NonNegative, Positive, extent_problem

MAX_GEOJSON_BYTES = 8 << 20
"""Largest world.geojson read, in bytes (the shipped worlds' are under 100 KiB)."""

LonLat = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SidewalkFeature:
    """A sidewalk centre line (lon/lat degrees, shape (N, 2)) and its width in metres."""

    lonlat: LonLat
    width_m: float


@dataclass(frozen=True, slots=True)
class TerrainFeature:
    """An area of one terrain class: polygon rings (exterior first), lon/lat degrees."""

    rings: tuple[LonLat, ...]
    terrain: str


@dataclass(frozen=True, slots=True)
class CircleObstacle:
    """A round obstacle (tree, bin) at a lon/lat point with a radius in metres."""

    lonlat: LonLat
    radius_m: float


@dataclass(frozen=True, slots=True)
class WallObstacle:
    """A thin obstacle along a lon/lat line (wall, bench), ``thickness_m`` metres thick."""

    lonlat: LonLat
    thickness_m: float


@dataclass(frozen=True, slots=True)
class GpsZoneFeature:
    """An area of degraded GPS; values blend in from the defaults over ``feather_m`` inside it."""

    rings: tuple[LonLat, ...]
    sigma_m: float
    tau_s: float
    white_sigma_m: float | None
    dropout_rate_hz: float
    hold_prob: float
    feather_m: float


@dataclass(frozen=True, slots=True)
class WaypointFeature:
    """A route point: route name, 0-based index and WGS84 position in degrees."""

    route: str
    index: int
    lat_deg: float
    lon_deg: float


@dataclass(slots=True)
class WorldFeatures:
    """Every feature of a ``world.geojson``, sorted by kind."""

    sidewalks: list[SidewalkFeature] = field(default_factory=list)
    terrain: list[TerrainFeature] = field(default_factory=list)
    circles: list[CircleObstacle] = field(default_factory=list)
    walls: list[WallObstacle] = field(default_factory=list)
    gps_zones: list[GpsZoneFeature] = field(default_factory=list)
    waypoints: list[WaypointFeature] = field(default_factory=list)
    routes: dict[str, tuple[WaypointFeature, ...]] = field(default_factory=dict)


MAX_WAYPOINTS = 10_000
"""Most waypoints of one route."""


# --------------------------------------------------------------------------------------------------
# the schema


class _GeoJson(BaseModel):
    """Strict values (no "1.5" for 1.5), finite numbers; members this schema does not name are ignored."""

    model_config = ConfigDict(strict=True, frozen=True, allow_inf_nan=False, extra="ignore")


def _on_earth(position: list[float]) -> list[float]:
    if not (-180.0 <= position[0] <= 180.0 and -90.0 <= position[1] <= 90.0):
        raise ValueError(f"position {position} is outside longitude [-180, 180] / latitude [-90, 90]")
    return position


Position = Annotated[list[float], Field(min_length=2, max_length=3), AfterValidator(_on_earth)]
"""[longitude, latitude] or [longitude, latitude, altitude], degrees (and metres)."""


def _closed(ring: list[list[float]]) -> list[list[float]]:
    if ring[0] != ring[-1]:
        raise ValueError("a ring's last position must equal its first")
    return ring


Ring = Annotated[list[Position], Field(min_length=4), AfterValidator(_closed)]


class _Geometry(_GeoJson):
    """A geometry whose positions all lie within the world's extent (the context's `frame`)."""

    type: str

    @field_validator("coordinates", check_fields=False)
    @classmethod
    def _within_world(cls, coordinates: list[object], info: ValidationInfo) -> list[object]:
        frame = (info.context or {}).get("frame")
        if isinstance(frame, LocalFrame):
            lonlat = _positions(coordinates)
            problem = extent_problem(frame, lonlat[:, 1], lonlat[:, 0])
            if problem:
                raise ValueError(problem)
        return coordinates


def _positions(coordinates: Sequence[object]) -> LonLat:
    """The lon/lat columns of every position of a geometry's nested coordinates, shape (N, 2)."""
    if coordinates and not isinstance(coordinates[0], list):
        return np.asarray([coordinates[:2]], dtype=float)
    return np.concatenate([_positions(part) for part in coordinates if isinstance(part, list)])


class Point(_Geometry):
    """A GeoJSON Point."""

    type: Literal["Point"]
    coordinates: Position


class LineString(_Geometry):
    """A GeoJSON LineString of at least two positions."""

    type: Literal["LineString"]
    coordinates: Annotated[list[Position], Field(min_length=2)]


class Polygon(_Geometry):
    """A GeoJSON Polygon: closed rings of at least four positions, the exterior first."""

    type: Literal["Polygon"]
    coordinates: Annotated[list[Ring], Field(min_length=1)]


class _Properties(_GeoJson):
    """The `properties` of one kind of feature, and the geometries it may have."""

    kind: str
    geometries: ClassVar[tuple[str, ...]]
    needs_by_geometry: ClassVar[dict[str, str]] = {}
    """A property this kind needs with a given geometry (an obstacle's size)."""


class SidewalkProperties(_Properties):
    """A sidewalk centre line: its width, metres."""

    geometries = ("LineString",)
    kind: Literal["sidewalk"]
    width_m: Positive


class TerrainProperties(_Properties):
    """An area of one terrain class: a class named in world.yaml (the context's `terrain_names`)."""

    geometries = ("Polygon",)
    kind: Literal["terrain"]
    terrain: str

    @field_validator("terrain")
    @classmethod
    def _known(cls, terrain: str, info: ValidationInfo) -> str:
        names = (info.context or {}).get("terrain_names", ())
        if isinstance(names, tuple) and names and terrain not in names:
            known = ", ".join(f"'{name}'" for name in names)
            raise ValueError(f"unknown terrain class '{terrain}'; known: {known}")
        return terrain


class ObstacleProperties(_Properties):
    """A round obstacle (a Point with `radius_m`) or a thin one (a LineString with `thickness_m`)."""

    geometries = ("Point", "LineString")
    needs_by_geometry = {"Point": "radius_m", "LineString": "thickness_m"}
    kind: Literal["obstacle"]
    radius_m: Positive | None = None
    thickness_m: Positive | None = None


class GpsZoneProperties(_Properties):
    """An area of degraded GPS (see `GpsZoneFeature`)."""

    geometries = ("Polygon",)
    kind: Literal["gps_zone"]
    sigma_m: Positive
    tau_s: Positive
    white_sigma_m: NonNegative | None = None
    dropout_rate_hz: NonNegative = 0.0
    hold_prob: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    feather_m: NonNegative = 0.0


class WaypointProperties(_Properties):
    """A route point: the route's name and the point's 0-based index in it."""

    geometries = ("Point",)
    kind: Literal["waypoint"]
    route: Annotated[str, Field(min_length=1)]
    index: Annotated[int, Field(ge=0, lt=MAX_WAYPOINTS)]


Properties = (
    SidewalkProperties | TerrainProperties | ObstacleProperties | GpsZoneProperties | WaypointProperties
)


class Feature(_GeoJson):
    """A GeoJSON Feature; its `properties.kind` says what it is and which geometry it needs."""

    type: Literal["Feature"]
    geometry: Annotated[Point | LineString | Polygon, Field(discriminator="type")]
    properties: Annotated[Properties, Field(discriminator="kind")]

    @field_validator("properties")
    @classmethod
    def _fits_geometry(cls, properties: _Properties, info: ValidationInfo) -> _Properties:
        geometry = info.data.get("geometry")  # absent when the geometry is invalid
        if not isinstance(geometry, _Geometry):
            return properties
        kind, shape = properties.kind, geometry.type
        if shape not in properties.geometries:
            raise ValueError(
                f"kind '{kind}' needs a {' or '.join(properties.geometries)} geometry, actually: {shape}"
            )
        needed = properties.needs_by_geometry.get(shape)
        if needed is not None and getattr(properties, needed) is None:
            raise ValueError(f"a {shape} {kind} needs property '{needed}'")
        return properties


class FeatureCollection(_GeoJson):
    """The whole ``world.geojson``."""

    type: Literal["FeatureCollection"]
    features: list[Feature]


# --------------------------------------------------------------------------------------------------
# reading


def read_world_geojson(path: Path, terrain_names: tuple[str, ...], frame: FrameSpec) -> WorldFeatures:
    """Parse and validate ``world.geojson``.

    Args:
        path: The file.
        terrain_names: Terrain classes defined in world.yaml (``terrain`` features must use them).
        frame: The world's reference point (every position must lie near it).

    Returns:
        The features, sorted by kind, with routes assembled from the waypoint features.

    Raises:
        WorldLoadError: Size, encoding and syntax errors, duplicate keys, every invalid feature and
            every gap or repeat in a route's waypoint indices, located.
    """
    doc = read_json(path, str(path), MAX_GEOJSON_BYTES, WorldLoadError, "GeoJSON")
    problems: list[LocatedProblem] = []
    context = {"terrain_names": terrain_names, "frame": frame.local()}
    collection = validate_located(FeatureCollection, doc, problems, context=context)
    if collection is None:
        raise WorldLoadError(problems)
    features = _sorted_by_kind(collection)
    problems.extend(_route_problems(collection, doc, features))
    if problems:
        raise WorldLoadError(problems)
    return features


def _sorted_by_kind(collection: FeatureCollection) -> WorldFeatures:
    features = WorldFeatures()
    for feature in collection.features:
        p, lonlat = feature.properties, _positions(feature.geometry.coordinates)
        if isinstance(p, SidewalkProperties):
            features.sidewalks.append(SidewalkFeature(lonlat, p.width_m))
        elif isinstance(p, TerrainProperties):
            features.terrain.append(TerrainFeature(_rings(feature.geometry.coordinates), p.terrain))
        elif isinstance(p, ObstacleProperties) and isinstance(feature.geometry, Point) and p.radius_m:
            features.circles.append(CircleObstacle(lonlat[0], p.radius_m))
        elif isinstance(p, ObstacleProperties) and p.thickness_m:
            features.walls.append(WallObstacle(lonlat, p.thickness_m))
        elif isinstance(p, GpsZoneProperties):
            values = p.model_dump(exclude={"kind"})
            features.gps_zones.append(GpsZoneFeature(rings=_rings(feature.geometry.coordinates), **values))
        elif isinstance(p, WaypointProperties):
            lon, lat = lonlat[0]
            features.waypoints.append(WaypointFeature(p.route, p.index, float(lat), float(lon)))
    return features


def _rings(coordinates: Sequence[object]) -> tuple[LonLat, ...]:
    return tuple(_positions(ring) for ring in coordinates if isinstance(ring, list))


def _route_problems(
    collection: FeatureCollection, doc: LocatedDocument, features: WorldFeatures
) -> list[LocatedProblem]:
    """Assemble `features.routes`; a problem at each repeated index and at each route with gaps."""
    problems: list[LocatedProblem] = []
    where: dict[tuple[str, int], int] = {}
    by_route: dict[str, dict[int, WaypointFeature]] = {}
    numbers = [n for n, f in enumerate(collection.features) if isinstance(f.properties, WaypointProperties)]
    for number, wp in zip(numbers, features.waypoints, strict=True):
        seen = by_route.setdefault(wp.route, {})
        if wp.index in seen:
            message = f"route '{wp.route}' has waypoint index {wp.index} twice"
            problems.append(field_problem(doc, ("features", number, "properties", "index"), message))
        seen[wp.index] = wp
        where[(wp.route, wp.index)] = number
    for name, points in by_route.items():
        missing = sorted(set(range(max(points) + 1)) - set(points))
        if missing:
            last = ("features", where[(name, max(points))], "properties", "index")
            shown = ", ".join(map(str, missing[:10])) + (
                f", ... ({len(missing)} in all)" if missing[10:] else ""
            )
            message = f"route '{name}': waypoint indices must run 0..n-1, missing [{shown}]"
            problems.append(field_problem(doc, last, message))
        features.routes[name] = tuple(points[i] for i in sorted(points))
    return problems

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
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path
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

from bt_nav.errors import LocatedProblem, WorldLoadError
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
    elevation: Annotated[FlatElevation | BowlElevation, Field(discriminator="model")]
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

"""What an OpenStreetMap object's tags make of it in a world: a sidewalk, a terrain area or an obstacle.

The rules follow the OpenStreetMap wiki's tag definitions; every size the map does not give has a
default here, with its source or marked assumed. `bt_nav.sim.osm_import` applies them to a file:

- ways with ``highway=footway|path|pedestrian|cycleway`` (``footway=sidewalk`` included) become
  sidewalks, as wide as their ``width`` (or ``est_width``) or `SIDEWALK_WIDTH_M` of their kind;
- areas (closed ways and multipolygon relations) become terrain of a class by their ``surface``, else
  by `AREA_TERRAIN` (``landuse``, ``leisure``, ``natural``, ``amenity=parking``); a walkable highway
  with ``area=yes``, or an ``area:highway``, is paved;
- ``natural=tree`` nodes become trees (trunk radius from ``circumference``), ``natural=tree_row`` ways
  trees every `TREE_ROW_SPACING_M`;
- ``building`` areas become walls along their outlines; barrier ways (`BARRIER_THICKNESS_M`) and bench
  ways become walls; bench, waste-basket and bollard nodes round obstacles (`POINT_OBSTACLES`).

Trees and buildings keep the names ``tree`` and ``building``: the GPS zones that
`bt_nav.sim.gps_geometry` derives (canopy, multipath beside buildings) go by those names.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass

Tags = Mapping[str, str]

WALKABLE_HIGHWAYS = ("footway", "path", "pedestrian", "cycleway")
"""``highway`` values a wheeled robot may drive along (steps, roads and tracks are left out)."""

SIDEWALK_WIDTH_M = {
    "sidewalk": 1.5,  # FHWA, Designing Sidewalks and Trails for Access (2001): 5 ft (1.5 m) minimum
    "footway": 2.0,  # assumed: a park footpath, as the narrowest paths of the shipped parks
    "path": 1.5,  # assumed: highway=path is a multi-use path, often a narrow trail
    "cycleway": 3.0,  # AASHTO Guide for the Development of Bicycle Facilities (2012): 10 ft two-way path
    "pedestrian": 5.0,  # assumed: a pedestrian street drawn as a line is a street's width
}
"""Sidewalk width by kind (``footway=sidewalk`` first, else the ``highway`` value) where the way has none."""

PAVED_SURFACES = frozenset(
    {"paved", "asphalt", "chipseal", "concrete", "concrete:plates", "concrete:lanes", "paving_stones",
     "sett", "unhewn_cobblestone", "cobblestone", "bricks", "metal", "wood", "rubber", "tartan"}
)  # fmt: skip
"""``surface`` values the wiki's Key:surface table says data users may treat as paved."""
GRASS_SURFACES = frozenset({"grass", "grass_paver", "artificial_turf"})
"""``surface`` values a robot meets as turf (artificial turf drives like mown grass: assumed)."""
LOOSE_SURFACES = frozenset(
    {"unpaved", "compacted", "fine_gravel", "gravel", "pebblestone", "rock", "ground", "dirt", "earth",
     "mud", "sand", "woodchips", "shells"}
)  # fmt: skip
"""``surface`` values Key:surface treats as unpaved, other than grass: the ``rough`` class."""

AREA_TERRAIN = {
    ("landuse", "grass"): "grass",
    ("landuse", "meadow"): "grass",
    ("landuse", "village_green"): "grass",
    ("landuse", "recreation_ground"): "grass",  # assumed: open green space, mostly lawn
    ("leisure", "park"): "grass",  # assumed: a park is mostly lawn between its paths
    ("leisure", "garden"): "grass",  # assumed
    ("leisure", "common"): "grass",  # assumed
    ("leisure", "dog_park"): "grass",  # assumed
    ("leisure", "golf_course"): "grass",
    ("leisure", "pitch"): "grass",  # assumed: a pitch without `surface` is turf
    ("natural", "grassland"): "grass",
    ("natural", "heath"): "rough",
    ("natural", "scrub"): "rough",
    ("natural", "wood"): "rough",
    ("landuse", "forest"): "rough",
    ("natural", "sand"): "rough",
    ("natural", "beach"): "rough",
    ("natural", "scree"): "rough",
    ("natural", "shingle"): "rough",
    ("natural", "bare_rock"): "rough",
    ("landuse", "flowerbed"): "rough",  # assumed: soil and mulch between plants
    ("leisure", "playground"): "rough",  # assumed: sand or wood chips under the equipment
    ("amenity", "parking"): "sidewalk",  # assumed: a car park is paved unless `surface` says otherwise
    ("place", "square"): "sidewalk",  # assumed: a town square is paved
}
"""Terrain class of an area by tag, where it has no ``surface`` (which decides first): the ground each tag's
wiki definition describes (grass, a forest floor, sand, scree), or where it leaves that open, assumed."""

TREE_TRUNK_RADIUS_M = 0.3
"""Trunk radius where a tree has no ``circumference`` (assumed: a park tree 0.6 m across; the shipped
parks' trees are 0.25-0.5 m)."""
TREE_ROW_SPACING_M = 8.0
"""Distance between the trees of a ``natural=tree_row`` (assumed: the wiki gives no spacing)."""
BUILDING_WALL_M = 0.5
"""Thickness of the walls drawn along a building's outline (assumed, as the shipped Aldrich building)."""
BARRIER_THICKNESS_M = {
    "wall": 0.3,  # assumed: a garden or park wall
    "retaining_wall": 0.3,  # assumed
    "city_wall": 1.0,  # assumed
    "fence": 0.2,  # assumed, as the shipped Encinitas fence
    "hedge": 1.0,  # assumed: a trimmed hedge
    "guard_rail": 0.2,  # assumed
}
"""Thickness of a barrier way by ``barrier`` value where it has no ``width`` (others, such as ``kerb`` or
``gate``, are passable and left out)."""
POINT_OBSTACLES = {
    ("amenity", "bench"): ("bench", 0.75),  # assumed: half a 1.5 m park bench, drawn round its node
    ("amenity", "waste_basket"): ("waste basket", 0.3),  # assumed, as the shipped parks' bins
    ("barrier", "bollard"): ("bollard", 0.1),  # assumed: a post 0.2 m across
}
"""Round obstacles by tag: name and radius, metres."""
BENCH_WAY_M = 0.6
"""Thickness of a bench drawn as a way (assumed: a seat's depth)."""
MAX_WIDTH_M = 50.0
"""Widest ``width`` taken from the map; a larger value is a mistake and the default is used."""

_NUMBER = r"(\d+(?:\.\d+)?)"
_UNITS_M = {"": 1.0, "m": 1.0, "km": 1000.0, "mi": 1609.344, "nmi": 1852.0}
_FEET_INCHES = re.compile(rf"{_NUMBER}'(?:{_NUMBER}\")?")
_METRIC = re.compile(rf"{_NUMBER}\s*(m|km|mi|nmi)?")


@dataclass(frozen=True, slots=True)
class Size:
    """A length in metres and where it came from (``OSM width=2 m``, or which default of this module)."""

    metres: float
    source: str

    @classmethod
    def default(cls, metres: float, what: str) -> Size:
        """One of this module's defaults, `what` naming it (``width of a footway``)."""
        return cls(metres, f"default {what} (bt_nav.sim.osm_tags)")


def parse_length_m(text: str) -> float | None:
    """A length tag's value in metres (Key:width: metres by default, ``2 m``, ``0.6 mi``, ``16'3"``).

    Returns None for anything else (``narrow``, ``2,5``, a negative or zero value).
    """
    value = text.strip()
    feet = _FEET_INCHES.fullmatch(value)
    if feet:
        metres = float(feet.group(1)) * 0.3048 + float(feet.group(2) or 0.0) * 0.0254
    else:
        metric = _METRIC.fullmatch(value)
        if metric is None:
            return None
        metres = float(metric.group(1)) * _UNITS_M[metric.group(2) or ""]
    return metres if 0.0 < metres <= MAX_WIDTH_M else None


def _tagged_length(tags: Tags, keys: tuple[str, ...]) -> Size | None:
    for key in keys:
        metres = parse_length_m(tags[key]) if key in tags else None
        if metres is not None:
            return Size(metres, f"OSM {key}={tags[key]}")
    return None


def sidewalk_kind(tags: Tags) -> str | None:
    """``sidewalk`` for ``footway=sidewalk``, else the walkable ``highway`` value; None: not a sidewalk."""
    highway = tags.get("highway")
    if highway not in WALKABLE_HIGHWAYS or tags.get("area") == "yes":
        return None
    return "sidewalk" if tags.get("footway") == "sidewalk" else highway


def sidewalk_width(tags: Tags, kind: str) -> Size:
    """The way's ``width`` (or ``est_width``), else the kind's default."""
    given = _tagged_length(tags, ("width", "est_width"))
    return given or Size.default(SIDEWALK_WIDTH_M[kind], f"width of a {kind}")


def terrain_class(tags: Tags) -> tuple[str, str] | None:
    """An area's terrain class and the tag that decides it: ``surface`` first, then `AREA_TERRAIN`.

    None where the area is no ground to drive on (a building) or is a line (a closed highway or barrier
    way without ``area=yes``, as Key:area has it).
    """
    if is_building(tags) or tags.get("area") == "no":
        return None
    if ("highway" in tags or "barrier" in tags) and tags.get("area") != "yes":
        return None
    surface = tags.get("surface")
    for surfaces, terrain in (
        (PAVED_SURFACES, "sidewalk"),
        (GRASS_SURFACES, "grass"),
        (LOOSE_SURFACES, "rough"),
    ):
        if surface in surfaces:
            return terrain, f"surface={surface}"
    for key in ("highway", "area:highway"):  # a highway here has area=yes
        if tags.get(key) in WALKABLE_HIGHWAYS:
            return "sidewalk", f"{key}={tags[key]}"
    for key, value in sorted(tags.items()):
        if (key, value) in AREA_TERRAIN:
            return AREA_TERRAIN[(key, value)], f"{key}={value}"
    return None


def tree_trunk(tags: Tags) -> Size:
    """A tree's trunk radius: from ``circumference`` (metres, at 1.3 m above ground), else the default."""
    circumference = _tagged_length(tags, ("circumference",))
    if circumference is None:
        return Size.default(TREE_TRUNK_RADIUS_M, "trunk radius")
    return Size(circumference.metres / (2.0 * math.pi), circumference.source)


def point_obstacle(tags: Tags) -> tuple[str, Size] | None:
    """A round obstacle's name and radius, for a bench, waste basket or bollard node; None otherwise."""
    for (key, value), (name, radius_m) in POINT_OBSTACLES.items():
        if tags.get(key) == value:
            return name, Size.default(radius_m, f"radius of a {name}")
    return None


def line_obstacle(tags: Tags) -> tuple[str, Size] | None:
    """A wall-like obstacle's name and thickness, for a barrier or bench way; None otherwise."""
    barrier = tags.get("barrier")
    if barrier in BARRIER_THICKNESS_M:
        name = barrier.replace("_", " ")
        default = Size.default(BARRIER_THICKNESS_M[barrier], f"thickness of a {name}")
        return name, _tagged_length(tags, ("width", "est_width")) or default
    if tags.get("amenity") == "bench":
        return "bench", Size.default(BENCH_WAY_M, "depth of a bench")
    return None


def is_building(tags: Tags) -> bool:
    """True for a ``building`` area (any value but ``no``)."""
    return tags.get("building", "no") != "no"

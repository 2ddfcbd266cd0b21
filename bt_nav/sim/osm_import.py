"""Reading an OpenStreetMap extract (``.osm`` XML or ``.osm.pbf``) into a world's features, cut to a box.

pyosmium, the OpenStreetMap community's binding of libosmium, reads the file twice: the multipolygon
relations first, then everything, with node locations cached so that ways have coordinates and closed
ways and multipolygons come back as areas. `bt_nav.sim.osm_tags` says what each tagged object
becomes; every feature is cut to the box (``--bbox``, else the file's own ``<bounds>``, else none: an
Overpass answer has no bounds) and the features are sorted by OSM id, so one file always gives the
same features. `bt_nav.sim.world_writer` writes them as a world folder.

Bad input is one line: an XML error located as libosmium locates it (``park.osm:12:2: unclosed
token``), anything else ``park.osm: message`` (not a map, too large, nothing to drive along).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import osmium
import osmium.osm

from bt_nav.errors import ConfigError, LocatedProblem, MapLoadError, SourceLocation
from bt_nav.geo import LocalFrame
from bt_nav.sim import osm_tags
from bt_nav.sim.box_clip import Box, LonLat, clip_line, clip_polygon

MAX_OSM_BYTES = {".osm": 64 << 20, ".pbf": 8 << 20}
"""Largest file read, by format: openstreetmap.org's Export stops at 50,000 nodes (a few MiB of XML),
so these hold a park many times over while a city's extract is refused before it is parsed (PBF packs
the same data several times tighter than XML: assumed 8 times)."""

FeatureKind = Literal["sidewalk", "terrain", "circle", "wall"]
_OSM_TYPES = {"node": 0, "way": 1, "relation": 2}
_XML_ERROR = re.compile(r"XML parsing error at line (\d+), column (\d+): (.*)")


@dataclass(frozen=True, slots=True)
class MapFeature:
    """One feature of the map: what it becomes, where in OSM it comes from, and its lon/lat geometry.

    Args:
        kind: ``sidewalk`` (a line), ``terrain`` (rings, exterior first), ``circle`` (one point, a round
            obstacle) or ``wall`` (a line, a thin obstacle).
        name: What it is (``footway``, ``tree``, ``building``, ``grass: leisure=park``).
        osm: The OSM object, ``node/5``, ``way/10`` or ``relation/20``.
        part: Which piece of that object (a line cut in two by the box, a tree of a row, a ring).
        geometry: Lon/lat degrees, each array (N, 2).
        size: The width, radius or thickness and its source (None for terrain).
        terrain: The terrain class (terrain only).
    """

    kind: FeatureKind
    name: str
    osm: str
    part: int
    geometry: tuple[LonLat, ...]
    size: osm_tags.Size | None = None
    terrain: str | None = None

    @property
    def order(self) -> tuple[int, int, int]:
        """Sort key: OSM type, id, part."""
        kind, number = self.osm.split("/")
        return _OSM_TYPES[kind], int(number), self.part


@dataclass(frozen=True, slots=True)
class MapExtract:
    """The features of a map file, sorted by `MapFeature.order`, and the box they were cut to."""

    features: tuple[MapFeature, ...]
    box: Box | None


def read_osm(path: Path, bbox: Box | None = None) -> MapExtract:
    """Read an OpenStreetMap file into features (`bt_nav.sim.osm_tags`'s rules), cut to a box.

    Args:
        path: A ``.osm`` (XML) or ``.osm.pbf`` file.
        bbox: The box to keep (default: the file's ``<bounds>``, if it has them).

    Returns:
        The features and the box.

    Raises:
        MapLoadError: Malformed XML, located.
        ConfigError: Not an OSM file name, unreadable, too large, not OSM data, or no sidewalk in the box;
            the message starts with the file's name.
    """
    display = str(path)
    _check_file(path, display)
    processor = osmium.FileProcessor(str(path)).with_areas().with_filter(osmium.filter.EmptyTagFilter())
    try:
        bounds = processor.header.box()
        box = bbox or (_box(bounds) if bounds.valid() else None)
        collector = _Collector(box)
        for obj in processor:
            collector.add(obj)
    except (RuntimeError, ValueError, osmium.InvalidLocationError) as error:
        raise _read_error(display, error) from None
    features = tuple(sorted(collector.features, key=lambda f: f.order))
    if not any(f.kind == "sidewalk" for f in features):
        where = "" if box is None else f" inside the box {box} (S,W,N,E)"
        walkable = ", ".join(f"highway={h}" for h in osm_tags.WALKABLE_HIGHWAYS)
        raise ConfigError(f"{display}: no way tagged {walkable}{where}: nothing for the robot to drive along")
    return MapExtract(features, box)


def _check_file(path: Path, display: str) -> None:
    """A regular file with an OSM suffix, within the size limit of its format."""
    suffix = ".pbf" if path.name.endswith(".pbf") else path.suffix
    if suffix not in MAX_OSM_BYTES:
        raise ConfigError(f"{display}: not an OpenStreetMap file name: expected .osm (XML) or .osm.pbf")
    try:
        status = path.stat()
    except OSError as error:
        raise ConfigError(f"{display}: cannot read file: {error.strerror or error}") from None
    if not path.is_file():
        raise ConfigError(f"{display}: cannot read file: not a regular file (a folder, pipe or device)")
    limit = MAX_OSM_BYTES[suffix]
    if status.st_size > limit:
        raise ConfigError(
            f"{display}: {status.st_size / (1 << 20):,.1f} MiB is more than a park's map (at most"
            f" {limit >> 20} MiB of {suffix}): export a smaller box around the park"
        )


def _read_error(display: str, error: Exception) -> MapLoadError | ConfigError:
    message = str(error)
    located = _XML_ERROR.fullmatch(message)
    if located:  # expat counts columns from 0
        where = SourceLocation(display, int(located.group(1)), int(located.group(2)) + 1)
        return MapLoadError([LocatedProblem(where, located.group(3))])
    if message.startswith("Unknown top-level element"):
        message = f"not OpenStreetMap XML ({message[0].lower()}{message[1:]}; expected <osm>)"
    return ConfigError(f"{display}: {message}")


def _box(bounds: osmium.osm.Box) -> Box:
    west, south = bounds.bottom_left.lon, bounds.bottom_left.lat
    return Box(west, south, bounds.top_right.lon, bounds.top_right.lat)


class _Collector:
    """Turns each tagged OSM object into features as the file is read (objects live only that long)."""

    def __init__(self, box: Box | None) -> None:
        self.box = box
        self.features: list[MapFeature] = []

    def add(self, obj: object) -> None:
        if isinstance(obj, osmium.osm.Node):
            self._node(obj)
        elif isinstance(obj, osmium.osm.Way):
            self._way(obj)
        elif isinstance(obj, osmium.osm.Area):
            self._area(obj)

    def _lines(self, points: LonLat) -> list[LonLat]:
        if len(points) < 2:
            return []
        return [points] if self.box is None else clip_line(points, self.box)

    def _node(self, node: osmium.osm.Node) -> None:
        if not node.location.valid():
            return
        point = np.array([[node.location.lon, node.location.lat]])
        if self.box is not None and not self.box.contains(point).all():
            return
        tags = dict(node.tags)
        osm = f"node/{node.id}"
        if tags.get("natural") == "tree":
            self.features.append(MapFeature("circle", "tree", osm, 0, (point,), osm_tags.tree_trunk(tags)))
            return
        found = osm_tags.point_obstacle(tags)
        if found is not None:
            self.features.append(MapFeature("circle", found[0], osm, 0, (point,), found[1]))

    def _way(self, way: osmium.osm.Way) -> None:
        tags = dict(way.tags)
        osm = f"way/{way.id}"
        points = _coordinates(way.nodes)
        kind = osm_tags.sidewalk_kind(tags)
        if kind is not None:
            width = osm_tags.sidewalk_width(tags, kind)
            name = kind if "name" not in tags else f"{kind}: {tags['name']}"
            for part, line in enumerate(self._lines(points)):
                self.features.append(MapFeature("sidewalk", name, osm, part, (line,), width))
        elif tags.get("natural") == "tree_row":
            trunk = osm_tags.tree_trunk(tags)
            trees = [
                tree for line in self._lines(points) for tree in _along(line, osm_tags.TREE_ROW_SPACING_M)
            ]
            for part, tree in enumerate(trees):
                self.features.append(MapFeature("circle", "tree", osm, part, (tree[None, :],), trunk))
        else:
            found = osm_tags.line_obstacle(tags)
            if found is not None:
                for part, line in enumerate(self._lines(points)):
                    self.features.append(MapFeature("wall", found[0], osm, part, (line,), found[1]))

    def _area(self, area: osmium.osm.Area) -> None:
        tags = dict(area.tags)
        osm = f"{'way' if area.from_way() else 'relation'}/{area.orig_id()}"
        outers = [(_coordinates(outer), [_coordinates(inner) for inner in area.inner_rings(outer)])
                  for outer in area.outer_rings()]  # fmt: skip
        if osm_tags.is_building(tags):
            size = osm_tags.Size.default(osm_tags.BUILDING_WALL_M, "thickness of a building's walls")
            rings = [ring for outer, inners in outers for ring in (outer, *inners)]
            lines = [line for ring in rings for line in self._lines(ring)]
            for part, line in enumerate(lines):
                self.features.append(MapFeature("wall", "building", osm, part, (line,), size))
            return
        found = osm_tags.terrain_class(tags)
        if found is None:
            return
        terrain, reason = found
        name = f"{terrain}: {reason}" + (f" ({tags['name']})" if "name" in tags else "")
        pieces = [piece for outer, inners in outers for piece in self._polygons([outer, *inners])]
        for part, piece in enumerate(pieces):
            self.features.append(MapFeature("terrain", name, osm, part, piece, terrain=terrain))

    def _polygons(self, rings: list[LonLat]) -> list[tuple[LonLat, ...]]:
        """A polygon's pieces inside the box, each (exterior, *holes) (none when it lies outside)."""
        return [tuple(rings)] if self.box is None else clip_polygon(rings, self.box)


def _coordinates(nodes: osmium.osm.NodeRefList) -> LonLat:
    """Lon/lat of the nodes whose location the file gave (a node missing from an extract is skipped)."""
    return np.array([[n.lon, n.lat] for n in nodes if n.location.valid()], dtype=float).reshape(-1, 2)


def _along(line: LonLat, spacing_m: float) -> list[LonLat]:
    """Points about `spacing_m` apart along a lon/lat line, both ends included (a tree row's trees)."""
    frame = LocalFrame(float(line[0, 1]), float(line[0, 0]))
    east, north = frame.to_enu(line[:, 1], line[:, 0])
    along = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(east), np.diff(north)))])
    count = max(1, round(float(along[-1]) / spacing_m))
    stations = np.linspace(0.0, float(along[-1]), count + 1)
    lat, lon = frame.to_geodetic(np.interp(stations, along, east), np.interp(stations, along, north))
    return [np.array([x, y]) for x, y in zip(np.atleast_1d(lon), np.atleast_1d(lat), strict=True)]

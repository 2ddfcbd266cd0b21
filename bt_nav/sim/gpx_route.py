"""Route waypoints from a GPX track: snapped to a world's sidewalks and spaced along the track.

The track is a line drawn in any map tool (a GPX track or route) or one recorded by a run (the
``GPS track`` of a run folder's ``track.gpx``). Its first track with points is taken (all segments, in
order), else its first route, else its waypoints. Each point is moved to the nearest point of a
sidewalk's centre line; waypoints are then placed at equal distances along that snapped line, as close
to the asked spacing as a whole number of legs allows (so the first and last waypoints are the track's
ends), and snapped again, so every waypoint lies on a sidewalk as the paper's were placed.
"""

from __future__ import annotations

import re
from pathlib import Path

import gpxpy
import gpxpy.gpx
import numpy as np
import numpy.typing as npt

from bt_nav.errors import ConfigError, LocatedProblem, MapLoadError, SourceLocation
from bt_nav.missions.yaml_source import read_text
from bt_nav.sim.world import World

FloatArray = npt.NDArray[np.float64]

MAX_GPX_BYTES = 16 << 20
"""Largest GPX file read (a phone's 1 Hz track of a whole day is a few MiB)."""
MAX_TRACK_POINTS = 50_000
"""Most track points (14 hours at 1 Hz)."""
MAX_SNAP_M = 25.0
"""Farthest a track point may lie from the world's sidewalks (assumed: a phone's GPS track or a line drawn
by hand lies within a few metres of the path it follows; farther, it is not on this world's paths)."""
_CHUNK = 4_000_000
"""Point-segment pairs measured at once while snapping (bounds the working memory)."""
_LOCATION = re.compile(r"(.*), line (\d+), column (\d+)(?: \(<string>, line \d+\))?")


def read_track(path: Path) -> FloatArray:
    """The latitude/longitude (degrees, shape (N, 2)) of a GPX file's track, route or waypoints.

    Raises:
        MapLoadError: Unreadable, too large, not UTF-8, or malformed XML (located where lxml says).
        ConfigError: Not GPX, or no points, or too many; the message starts with the file's name.
    """
    display = str(path)
    text = read_text(path, display, MAX_GPX_BYTES, "GPX", MapLoadError)
    try:
        gpx = gpxpy.parse(text)
    except gpxpy.gpx.GPXXMLSyntaxException as error:
        message = str(error).removeprefix("Error parsing XML: ")
        located = _LOCATION.fullmatch(message)
        if located is None:
            raise ConfigError(f"{display}: {message}") from None
        where = SourceLocation(display, int(located.group(2)), int(located.group(3)))
        raise MapLoadError([LocatedProblem(where, located.group(1))]) from None
    except gpxpy.gpx.GPXException as error:
        raise ConfigError(f"{display}: not a readable GPX file ({error})") from None
    points = _points(gpx)
    if not points:
        raise ConfigError(f"{display}: no track, route or waypoint with a position")
    if len(points) > MAX_TRACK_POINTS:
        raise ConfigError(f"{display}: {len(points):,} track points; at most {MAX_TRACK_POINTS:,}")
    return np.array(points, dtype=float)


def _points(gpx: gpxpy.gpx.GPX) -> list[tuple[float, float]]:
    for track in gpx.tracks:
        points = [(p.latitude, p.longitude) for segment in track.segments for p in segment.points]
        if points:
            return points
    for route in gpx.routes:
        if route.points:
            return [(p.latitude, p.longitude) for p in route.points]
    return [(p.latitude, p.longitude) for p in gpx.waypoints]


def snap_to_sidewalks(world: World, points_en: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The nearest point of any sidewalk centre line to each east/north point (N, 2), and the distance."""
    starts = np.concatenate([line[:-1] for line in world.sidewalk_polylines])
    steps = np.concatenate([np.diff(line, axis=0) for line in world.sidewalk_polylines])
    lengths2 = np.maximum(np.sum(steps**2, axis=1), 1e-12)
    snapped = np.empty_like(points_en)
    distance = np.empty(len(points_en))
    chunk = max(1, _CHUNK // len(starts))
    for first in range(0, len(points_en), chunk):
        points = points_en[first : first + chunk, None, :]
        t = np.clip(np.sum((points - starts) * steps, axis=2) / lengths2, 0.0, 1.0)
        nearest = starts + t[:, :, None] * steps
        gaps = np.hypot(*(points - nearest).transpose(2, 0, 1))
        best = np.argmin(gaps, axis=1)
        rows = np.arange(len(best))
        snapped[first : first + chunk] = nearest[rows, best]
        distance[first : first + chunk] = gaps[rows, best]
    return snapped, distance


def route_along(world: World, track_latlon: FloatArray, spacing_m: float, source: str) -> FloatArray:
    """Waypoints (latitude, longitude, shape (N, 2)) on `world`'s sidewalks about `spacing_m` apart.

    Args:
        world: The world whose sidewalks the waypoints lie on.
        track_latlon: The track (`read_track`).
        spacing_m: The distance between waypoints along the snapped track, metres (> 0).
        source: The track file's name, for messages.

    Raises:
        ConfigError: A track point farther than `MAX_SNAP_M` from every sidewalk, or a track that is one
            point once snapped.
    """
    east, north = world.frame.to_enu(track_latlon[:, 0], track_latlon[:, 1])
    snapped, gap = snap_to_sidewalks(world, np.stack([east, north], axis=1))
    worst = int(np.argmax(gap))
    if gap[worst] > MAX_SNAP_M:
        lat, lon = track_latlon[worst]
        raise ConfigError(
            f"{source}: point {worst + 1} (lat {lat:.6f}, lon {lon:.6f}) is {gap[worst]:,.0f} m from the"
            f" nearest sidewalk of world '{world.name}'; a track may stray at most {MAX_SNAP_M:g} m from them"
        )
    moved = np.concatenate([[True], np.any(np.diff(snapped, axis=0) != 0.0, axis=1)])
    line = snapped[moved]
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
    if len(line) < 2:
        raise ConfigError(f"{source}: the track is a single point on the sidewalks; a route needs a line")
    legs = max(1, round(float(along[-1]) / spacing_m))
    stations = np.linspace(0.0, float(along[-1]), legs + 1)
    placed = np.stack(
        [np.interp(stations, along, line[:, 0]), np.interp(stations, along, line[:, 1])], axis=1
    )
    on_path, _ = snap_to_sidewalks(world, placed)
    lat, lon = world.frame.to_geodetic(on_path[:, 0], on_path[:, 1])
    return np.stack([np.atleast_1d(lat), np.atleast_1d(lon)], axis=1)

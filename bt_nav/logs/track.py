"""GPX 1.1 (gpxpy: GPS track and the simulator's true track) and GeoJSON of a run, rewritten atomically."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gpxpy
import gpxpy.gpx

from bt_nav.blackboard.events import Event
from bt_nav.blackboard.mission import Waypoint
from bt_nav.clock import WallClock
from bt_nav.drivers.nmea import UERE_M
from bt_nav.logs import TRACK_GPX, TRIAL_GEOJSON
from bt_nav.logs.records import TimeBase, file_record, waypoint_number
from bt_nav.runner import StepRecord

GPS_FIX_UERE_M = UERE_M[1]
"""`<hdop>` = accuracy / UERE of a plain GPS fix: the inverse of how bt_nav.drivers.nmea reads HDOP."""

_MARKED = ("arrival", "skip", "shortcut")
GPS_TRACK = "GPS track"
"""The name of the GPX track of the fixes (the simulator's true track is a second track, named apart)."""


@dataclass(frozen=True, slots=True)
class TrackPoint:
    """One position of a track: a GPS fix (with its accuracy) or a true pose (accuracy None)."""

    t_s: float
    lat_deg: float
    lon_deg: float
    accuracy_m: float | None = None


def _atomic_write(path: Path, text: str) -> None:
    temporary = path.with_suffix(path.suffix + ".tmp")
    temporary.write_text(text, encoding="utf-8")
    os.replace(temporary, path)


class TrackWriter:
    """A `LoopObserver` that records fixes, true poses and marks, and keeps `track.gpx`/`trial.geojson` valid.

    Files are rewritten (atomically, by rename) at most once per `flush_period_s` of wall time and on
    `close()`, so a killed run leaves valid files that lack at most the last second. An arrival or skip
    before the first fix is marked at the next fix (or, if none comes, at its waypoint).

    Args:
        run_dir: The run folder.
        route: The mission's waypoints.
        times: Absolute times of clock seconds (simulated epoch, or wall clock on the robot).
        flush_period_s: Wall seconds between rewrites.
    """

    def __init__(
        self,
        run_dir: Path,
        route: Sequence[Waypoint],
        times: TimeBase | None = None,
        flush_period_s: float = 1.0,
    ) -> None:
        self.run_dir = run_dir
        self.route = tuple(route)
        self.times = times or TimeBase()
        self.flush_period_s = flush_period_s
        self.points: list[TrackPoint] = []
        self.truth: list[TrackPoint] = []
        self.marks: list[dict[str, Any]] = []
        self._unplaced: list[Event] = []
        self._wall = WallClock()
        self._next_flush_s = 0.0

    def on_event(self, event: Event) -> None:
        """Keep arrivals, skips and shortcuts to mark them on the map, at the latest fix."""
        if event.name not in _MARKED:
            return
        if self.points:
            self._mark(event, self.points[-1].lat_deg, self.points[-1].lon_deg)
        else:
            self._unplaced.append(event)

    def _mark(self, event: Event, lat_deg: float, lon_deg: float) -> None:
        self.marks.append(
            {**file_record(event.as_dict(), self.route), "lat_deg": lat_deg, "lon_deg": lon_deg}
        )

    def on_step(self, step: StepRecord) -> None:
        """Record the true pose and any fresh fix; rewrite the files when the flush period has passed."""
        self.times.anchor(step.t_s)
        truth = step.snapshot.truth
        if "lat_deg" in truth and "lon_deg" in truth:
            self.truth.append(TrackPoint(step.t_s, truth["lat_deg"], truth["lon_deg"]))
        fix = step.snapshot.gps
        if fix is None or not fix.fresh:
            return
        self.points.append(TrackPoint(fix.time_s, fix.lat_deg, fix.lon_deg, fix.accuracy_m))
        for event in self._unplaced:
            self._mark(event, fix.lat_deg, fix.lon_deg)
        self._unplaced.clear()
        if self._wall.now() >= self._next_flush_s:
            self.flush()

    def flush(self) -> None:
        """Write both files now."""
        self._next_flush_s = self._wall.now() + self.flush_period_s
        _atomic_write(self.run_dir / TRACK_GPX, self.gpx().to_xml(version="1.1"))
        _atomic_write(self.run_dir / TRIAL_GEOJSON, json.dumps(self.geojson()))

    def close(self) -> None:
        """Final write; marks still waiting for a fix go at their waypoints."""
        for event in self._unplaced:
            index = event.fields.get("waypoint", event.fields.get("skipped"))
            if isinstance(index, int) and 0 <= index < len(self.route):
                self._mark(event, self.route[index].lat_deg, self.route[index].lon_deg)
        self._unplaced.clear()
        self.flush()

    def gpx(self) -> gpxpy.gpx.GPX:
        """Route as GPX waypoints and a route; the fixes (with `<hdop>`) and the true poses as two tracks.

        The metadata `<time>` is the run's clock zero, so a fix's time minus it is the clock second
        that events.jsonl uses (on the robot the wall clock's, which nothing else in the folder holds).
        """
        gpx = gpxpy.gpx.GPX()
        gpx.creator = "bt_nav"
        gpx.time = self.times.at(0.0)
        route = gpxpy.gpx.GPXRoute(name="mission route")
        for index, waypoint in enumerate(self.route):
            number = f"WP{waypoint_number(index)}"
            gpx.waypoints.append(gpxpy.gpx.GPXWaypoint(
                waypoint.lat_deg, waypoint.lon_deg, name=waypoint.name, description=number))  # fmt: skip
            route.points.append(
                gpxpy.gpx.GPXRoutePoint(waypoint.lat_deg, waypoint.lon_deg, name=waypoint.name)
            )
        gpx.routes.append(route)
        gpx.tracks.append(self._gpx_track(GPS_TRACK, self.points))
        if self.truth:
            gpx.tracks.append(self._gpx_track("true track (simulator)", self.truth))
        return gpx

    def _gpx_track(self, name: str, points: Sequence[TrackPoint]) -> gpxpy.gpx.GPXTrack:
        segment = gpxpy.gpx.GPXTrackSegment()
        for point in points:
            hdop = None if point.accuracy_m is None else round(point.accuracy_m / GPS_FIX_UERE_M, 2)
            time = self.times.at(point.t_s)
            segment.points.append(
                gpxpy.gpx.GPXTrackPoint(point.lat_deg, point.lon_deg, time=time, horizontal_dilution=hdop)
            )
        track = gpxpy.gpx.GPXTrack(name=name)
        track.segments.append(segment)
        return track

    def geojson(self) -> dict[str, Any]:
        """A FeatureCollection: route line, numbered waypoints, GPS track, true track, arrival/skip marks."""
        features: list[dict[str, Any]] = [
            _line("route", [(w.lon_deg, w.lat_deg) for w in self.route]),
            _line("track", [(p.lon_deg, p.lat_deg) for p in self.points]),
        ]
        if self.truth:
            features.append(_line("true_track", [(p.lon_deg, p.lat_deg) for p in self.truth]))
        for index, waypoint in enumerate(self.route):
            features.append(_point("waypoint", waypoint.lon_deg, waypoint.lat_deg,
                                   waypoint=waypoint_number(index), name=waypoint.name))  # fmt: skip
        for mark in self.marks:
            features.append(_point(mark["event"], mark["lon_deg"], mark["lat_deg"], **mark))
        return {"type": "FeatureCollection", "features": features}


def _line(kind: str, coordinates: Sequence[tuple[float | None, float | None]]) -> dict[str, Any]:
    return {"type": "Feature", "properties": {"kind": kind},
            "geometry": {"type": "LineString", "coordinates": [list(c) for c in coordinates]}}  # fmt: skip


def _point(kind: str, lon: float, lat: float, **properties: Any) -> dict[str, Any]:
    from bt_nav.logs.jsonl import json_safe

    return {"type": "Feature", "properties": {"kind": kind, **json_safe(properties)},
            "geometry": {"type": "Point", "coordinates": [lon, lat]}}  # fmt: skip

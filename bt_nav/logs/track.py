"""The GPS track as GPX 1.1 (gpxpy) and route + track as GeoJSON, rewritten atomically as the run goes."""

from __future__ import annotations

import datetime as dt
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
from bt_nav.logs import TRACK_GPX, TRIAL_GEOJSON
from bt_nav.runner import StepRecord

EPOCH = dt.datetime(2026, 1, 1, tzinfo=dt.UTC)
"""GPX needs absolute times: clock seconds are written as offsets from this (or the mission's) start."""


@dataclass(frozen=True, slots=True)
class TrackPoint:
    """One GPS fix of the track, with the simulator's true position where known."""

    t_s: float
    lat_deg: float
    lon_deg: float
    accuracy_m: float
    true_lat_deg: float | None
    true_lon_deg: float | None


def _atomic_write(path: Path, text: str) -> None:
    temporary = path.with_suffix(path.suffix + ".tmp")
    temporary.write_text(text, encoding="utf-8")
    os.replace(temporary, path)


class TrackWriter:
    """A `LoopObserver` that records each fresh fix and keeps `track.gpx`/`trial.geojson` valid on disk.

    Files are rewritten (atomically, by rename) at most once per `flush_period_s` of wall time and on
    `close()`, so a killed run leaves valid files that lack at most the last second.

    Args:
        run_dir: The run folder.
        route: The mission's waypoints.
        start_time: Absolute time of clock zero, for GPX timestamps.
        flush_period_s: Wall seconds between rewrites.
    """

    def __init__(
        self,
        run_dir: Path,
        route: Sequence[Waypoint],
        start_time: dt.datetime = EPOCH,
        flush_period_s: float = 1.0,
    ) -> None:
        self.run_dir = run_dir
        self.route = tuple(route)
        self.start_time = start_time
        self.flush_period_s = flush_period_s
        self.points: list[TrackPoint] = []
        self.marks: list[dict[str, Any]] = []
        self._wall = WallClock()
        self._next_flush_s = 0.0

    def on_event(self, event: Event) -> None:
        """Keep arrivals and skips to mark them on the map."""
        if event.name in ("arrival", "skip", "shortcut") and self.points:
            last = self.points[-1]
            self.marks.append({"event": event.name, "t_s": event.t_s, "lat_deg": last.lat_deg,
                               "lon_deg": last.lon_deg, **event.fields})  # fmt: skip

    def on_step(self, step: StepRecord) -> None:
        """Record a fresh fix; rewrite the files when the flush period has passed."""
        fix = step.snapshot.gps
        if fix is None or not fix.fresh:
            return
        truth = step.snapshot.truth
        self.points.append(
            TrackPoint(
                fix.time_s,
                fix.lat_deg,
                fix.lon_deg,
                fix.accuracy_m,
                truth.get("lat_deg"),
                truth.get("lon_deg"),
            )
        )
        if self._wall.now() >= self._next_flush_s:
            self.flush()

    def flush(self) -> None:
        """Write both files now."""
        self._next_flush_s = self._wall.now() + self.flush_period_s
        _atomic_write(self.run_dir / TRACK_GPX, self.gpx().to_xml(version="1.1"))
        _atomic_write(self.run_dir / TRIAL_GEOJSON, json.dumps(self.geojson()))

    def close(self) -> None:
        """Final write."""
        self.flush()

    def gpx(self) -> gpxpy.gpx.GPX:
        """Route as GPX waypoints and a route, the fixes as a track segment."""
        gpx = gpxpy.gpx.GPX()
        gpx.creator = "bt_nav"
        route = gpxpy.gpx.GPXRoute(name="mission route")
        for waypoint in self.route:
            gpx.waypoints.append(
                gpxpy.gpx.GPXWaypoint(waypoint.lat_deg, waypoint.lon_deg, name=waypoint.name)
            )
            route.points.append(
                gpxpy.gpx.GPXRoutePoint(waypoint.lat_deg, waypoint.lon_deg, name=waypoint.name)
            )
        gpx.routes.append(route)
        segment = gpxpy.gpx.GPXTrackSegment()
        for point in self.points:
            segment.points.append(gpxpy.gpx.GPXTrackPoint(
                point.lat_deg, point.lon_deg, time=self.start_time + dt.timedelta(seconds=point.t_s),
                horizontal_dilution=None, comment=f"accuracy_m={point.accuracy_m:.1f}"))  # fmt: skip
        track = gpxpy.gpx.GPXTrack(name="GPS track")
        track.segments.append(segment)
        gpx.tracks.append(track)
        return gpx

    def geojson(self) -> dict[str, Any]:
        """A FeatureCollection: route line, numbered waypoints, GPS track, true track, arrival/skip marks."""
        features: list[dict[str, Any]] = [
            _line("route", [(w.lon_deg, w.lat_deg) for w in self.route]),
            _line("track", [(p.lon_deg, p.lat_deg) for p in self.points]),
        ]
        truth = [(p.true_lon_deg, p.true_lat_deg) for p in self.points if p.true_lat_deg is not None]
        if truth:
            features.append(_line("true_track", truth))
        for index, waypoint in enumerate(self.route):
            features.append(
                _point("waypoint", waypoint.lon_deg, waypoint.lat_deg, index=index, name=waypoint.name)
            )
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

"""Trial logs: events.jsonl flushed per event, GPX 1.1 and GeoJSON that parse back, the summary."""

from __future__ import annotations

import json
from pathlib import Path

import gpxpy
import pytest

from bt_nav.blackboard.events import Event
from bt_nav.clock import SimClock
from bt_nav.drivers.sim import SimDriver
from bt_nav.errors import ConfigError
from bt_nav.logs.jsonl import EventsWriter, read_events
from bt_nav.logs.summary import write_summary
from bt_nav.logs.track import TrackWriter
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop
from bt_nav.sim.world import load_world
from bt_nav.tree import create_mission_tree

ROUTE = "encinitas_community_park"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One short simulated Encinitas run, logged."""
    folder = tmp_path_factory.mktemp("run")
    route = load_world("encinitas").routes[ROUTE][:3]
    clock = SimClock()
    events = EventsWriter(folder / "events.jsonl")
    track = TrackWriter(folder, route)
    loop = ControlLoop(SimDriver.for_world("encinitas", ROUTE, seed=1, clock=clock),
                       create_mission_tree(PatienceModel.for_serotonin("low")), clock, route, seed=1,
                       observers=[events, track], time_limit_s=400.0)  # fmt: skip
    result = loop.run()
    events.close()
    track.close()
    write_summary(folder, result, {"seed": 1})
    return folder


def test_events_are_json_lines_with_time_and_name(run_dir: Path) -> None:
    records = [record for _, record in read_events(run_dir / "events.jsonl")]
    assert records[0]["event"] == "mission_start" and records[-1]["event"] == "mission_end"
    assert all(isinstance(r["t_s"], float | int) for r in records)
    assert {"arrival", "command", "patience_draw"} <= {r["event"] for r in records}


def test_gpx_is_valid_gpx_1_1_with_route_and_track(run_dir: Path) -> None:
    text = (run_dir / "track.gpx").read_text()
    assert 'version="1.1"' in text
    gpx = gpxpy.parse(text)
    assert len(gpx.waypoints) == 3 and len(gpx.routes[0].points) == 3
    points = gpx.tracks[0].segments[0].points
    assert len(points) > 20
    assert all(33.0 < p.latitude < 33.1 for p in points)


def test_geojson_has_route_track_and_waypoints(run_dir: Path) -> None:
    collection = json.loads((run_dir / "trial.geojson").read_text())
    kinds = [f["properties"]["kind"] for f in collection["features"]]
    assert {"route", "track", "true_track", "waypoint", "arrival"} <= set(kinds)
    track = next(f for f in collection["features"] if f["properties"]["kind"] == "track")
    assert track["geometry"]["type"] == "LineString" and len(track["geometry"]["coordinates"]) > 20


def test_summary_counts_match_the_records(run_dir: Path) -> None:
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["reached"] + summary["skipped"] + summary["not_targeted"] <= 3
    assert summary["settings"] == {"seed": 1}
    rows = (run_dir / "summary.csv").read_text().splitlines()
    assert rows[0].startswith("waypoint,outcome,time_on_target_s") and len(rows) == 4


def test_each_event_is_on_disk_as_soon_as_it_is_written(tmp_path: Path) -> None:
    writer = EventsWriter(tmp_path / "events.jsonl")
    writer.on_event(Event(1.5, "obstacle", {"centre_m": float("inf")}))
    assert json.loads((tmp_path / "events.jsonl").read_text()) == {
        "t_s": 1.5,
        "event": "obstacle",
        "centre_m": None,
    }
    writer.close()


def test_a_torn_last_line_is_ignored_but_a_bad_middle_line_is_located(tmp_path: Path) -> None:
    path = tmp_path / "events.jsonl"
    path.write_text('{"t_s": 0, "event": "a"}\n{"t_s": 1, "ev')
    assert [r["event"] for _, r in read_events(path)] == ["a"]
    path.write_text('{"t_s": 0, "event": "a"}\nnot json\n{"t_s": 1, "event": "b"}\n')
    with pytest.raises(ConfigError, match=r"events.jsonl:2: not a JSON event line"):
        read_events(path)

"""Trial logs: events.jsonl flushed per event, GPX 1.1 and GeoJSON that parse back, the summary, run.json.

Every file numbers waypoints 1-based with names (WP1..WPn) and rounds times to ms.
"""

from __future__ import annotations

import base64
import datetime as dt
import hashlib
import json
import socket
from collections import Counter
from pathlib import Path

import cv2
import gpxpy
import numpy as np
import py_trees
import pytest
import yaml
from mcap.reader import make_reader

from bt_nav.blackboard.command import MotorCommand
from bt_nav.blackboard.events import Event
from bt_nav.blackboard.mission import Waypoint
from bt_nav.blackboard.sensors import CameraFrame, GpsFix, SensorSnapshot
from bt_nav.errors import BtNavError, ConfigError
from bt_nav.experiments.protocol import TrialSpec
from bt_nav.experiments.results import TrialOutcome, WaypointRow, write_trials_csv
from bt_nav.logs.foxglove_live import FoxgloveSink
from bt_nav.logs.jsonl import EventsWriter, read_events
from bt_nav.logs.mcap import read_mcap
from bt_nav.logs.messages import TOPICS, RunMessages
from bt_nav.logs.records import SIM_EPOCH, TimeBase, file_record
from bt_nav.logs.track import TrackWriter
from bt_nav.missions.loader import load_mission
from bt_nav.runner import StepRecord
from bt_nav.settings import RunSettings
from bt_nav.trial import TrialLog, plan_trial, run_trial

ROOT = Path(__file__).parents[1]
MISSION = ROOT / "trees" / "encinitas_low.yaml"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One simulated Encinitas run (low serotonin, seed 1: 10 arrivals), logged as `bt-nav run` logs it."""
    folder = tmp_path_factory.mktemp("run")
    plan = plan_trial(load_mission(MISSION), RunSettings(seed=1, phone_token="secret"))
    log = TrialLog(folder, plan)
    try:
        log.finish(run_trial(plan, log.observers))
    finally:
        log.close()
    return folder


def _loop_events(run_dir: Path) -> list[dict[str, object]]:
    records = [record for _, record in read_events(run_dir / "events.jsonl")]
    return [r for r in records if r["event"] not in ("trial", "view")]


def test_events_are_json_lines_with_time_and_name(run_dir: Path) -> None:
    records = _loop_events(run_dir)
    assert records[0]["event"] == "mission_start" and records[-1]["event"] == "mission_end"
    assert all(isinstance(r["t_s"], float | int) for r in records)
    assert {"arrival", "command", "patience_draw"} <= {r["event"] for r in records}


def test_gpx_is_valid_gpx_1_1_with_route_and_track(run_dir: Path) -> None:
    text = (run_dir / "track.gpx").read_text()
    assert 'version="1.1"' in text
    gpx = gpxpy.parse(text)
    assert len(gpx.waypoints) == 10 and len(gpx.routes[0].points) == 10
    points = gpx.tracks[0].segments[0].points
    assert len(points) > 20
    assert all(33.0 < p.latitude < 33.1 for p in points)


def test_gpx_holds_hdop_and_the_true_track_as_a_second_track(run_dir: Path) -> None:
    gpx = gpxpy.parse((run_dir / "track.gpx").read_text())
    fixes, truth = (track.segments[0].points for track in gpx.tracks)
    assert [track.name for track in gpx.tracks] == ["GPS track", "true track (simulator)"]
    assert all(p.horizontal_dilution is not None and p.horizontal_dilution > 0 for p in fixes)
    assert "<cmt>" not in (run_dir / "track.gpx").read_text()
    assert len(truth) > len(fixes) and truth[0].time == SIM_EPOCH
    summary = json.loads((run_dir / "summary.json").read_text())
    assert gpx.tracks[1].length_2d() == pytest.approx(summary["distance_m"], rel=0.02)


def test_on_the_robot_gpx_times_are_wall_clock_times(tmp_path: Path) -> None:
    writer = TrackWriter(tmp_path, [Waypoint(33.0, -117.0, "WP1")], TimeBase(wall_clock=True))
    writer.times.anchor(5.0)
    writer.on_step(_step(10.0, SensorSnapshot(10.0, gps=GpsFix(33.0, -117.0, 4.0, 10.0))))  # type: ignore[arg-type]
    writer.close()
    point = gpxpy.parse((tmp_path / "track.gpx").read_text()).tracks[0].segments[0].points[0]
    assert abs((point.time - dt.datetime.now(dt.UTC)).total_seconds() - 5.0) < 2.0


def test_geojson_has_route_track_waypoints_and_every_arrival(run_dir: Path) -> None:
    collection = json.loads((run_dir / "trial.geojson").read_text())
    kinds = [f["properties"]["kind"] for f in collection["features"]]
    assert {"route", "track", "true_track", "waypoint", "arrival"} <= set(kinds)
    track = next(f for f in collection["features"] if f["properties"]["kind"] == "track")
    assert track["geometry"]["type"] == "LineString" and len(track["geometry"]["coordinates"]) > 20
    arrivals = [f["properties"] for f in collection["features"] if f["properties"]["kind"] == "arrival"]
    logged = [r for r in _loop_events(run_dir) if r["event"] == "arrival"]
    assert [a["waypoint_name"] for a in arrivals] == [r["waypoint_name"] for r in logged]
    assert arrivals[0]["waypoint"] == 1 and len(arrivals) == 10  # WP1 is reached before the first fix


def test_an_arrival_before_any_fix_is_marked_at_its_waypoint(tmp_path: Path) -> None:
    writer = TrackWriter(tmp_path, [Waypoint(33.0, -117.0, "gate"), Waypoint(33.1, -117.1, "pond")])
    writer.on_event(Event(0.5, "arrival", {"waypoint": 1}))
    writer.close()
    marks = [f for f in json.loads((tmp_path / "trial.geojson").read_text())["features"]
             if f["properties"]["kind"] == "arrival"]  # fmt: skip
    assert marks[0]["geometry"]["coordinates"] == [-117.1, 33.1]
    assert marks[0]["properties"]["waypoint"] == 2 and marks[0]["properties"]["waypoint_name"] == "pond"


def test_summary_counts_match_the_records_in_the_file_convention(run_dir: Path) -> None:
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["reached"] + summary["skipped"] + summary["passed"] == 10
    assert summary["settings"]["seed"] == 1
    assert [row["waypoint"] for row in summary["waypoints"]] == list(range(1, 11))
    assert [row["waypoint_name"] for row in summary["waypoints"]] == [f"WP{i}" for i in range(1, 11)]
    rows = (run_dir / "summary.csv").read_text().splitlines()
    assert rows[0].startswith("waypoint,waypoint_name,outcome,time_on_target_s") and len(rows) == 11
    assert rows[1].startswith("1,WP1,reached,")


def test_event_lines_number_waypoints_from_1_with_names_and_times_in_ms(run_dir: Path) -> None:
    events = _loop_events(run_dir)
    arrivals = [r for r in events if r["event"] == "arrival"]
    assert [(r["waypoint"], r["waypoint_name"]) for r in arrivals] == [(i, f"WP{i}") for i in range(1, 11)]
    times = [float(value) for r in events for key, value in r.items()  # type: ignore[arg-type]
             if key.endswith("_s") and isinstance(value, float)]  # fmt: skip
    assert times and all(round(t, 3) == t for t in times)


def test_file_record_converts_every_waypoint_field_and_leaves_memory_indices_alone() -> None:
    route = [Waypoint(0.0, 0.0, "WP1"), Waypoint(0.0, 0.0, "fountain"), Waypoint(0.0, 0.0, "WP3")]
    event = Event(274.99999999999403, "shortcut", {"skipped": 0, "target": 2, "skip_time_s": 68.00049})
    record = file_record(event.as_dict(), route)
    assert record == {"t_s": 275.0, "event": "shortcut", "skipped": 1, "skipped_name": "WP1", "target": 3,
                      "target_name": "WP3", "skip_time_s": 68.0}  # fmt: skip
    assert event.fields["skipped"] == 0
    assert file_record({"waypoint": 1, "shortcut_target": True}, route)["waypoint_name"] == "fountain"


def test_run_json_says_what_ran_and_tree_yaml_loads_back(run_dir: Path) -> None:
    info = json.loads((run_dir / "run.json").read_text())
    assert info["bt_nav_version"] and info["seed"] == 1 and info["plan"]["world"] == "encinitas"
    assert info["git"] is None or len(info["git"]["commit"]) == 40
    assert info["settings"]["phone_token"] == "<set>"  # secrets never reach a run folder
    assert info["mission_file"]["digest"] == "sha256:" + hashlib.sha256(MISSION.read_bytes()).hexdigest()
    world_files = info["world"]["files"]
    assert {Path(path).name for path in world_files} == {"world.yaml", "world.geojson"}
    assert all(digest == "sha256:" + hashlib.sha256(Path(path).read_bytes()).hexdigest()
               for path, digest in world_files.items())  # fmt: skip
    tree = yaml.safe_load((run_dir / "tree.yaml").read_text())["tree"]
    assert tree["name"] == "Mission" and (run_dir / "tree.yaml").read_text() == info["tree_yaml"]


def _step(t_s: float, snapshot: SensorSnapshot) -> object:
    from types import SimpleNamespace

    return SimpleNamespace(t_s=t_s, snapshot=snapshot)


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


def test_run_mcap_reads_back_with_the_mcap_reader_and_matches_the_other_files(run_dir: Path) -> None:
    with (run_dir / "run.mcap").open("rb") as stream:
        reader = make_reader(stream)
        schemas = {channel.topic: reader.get_summary().schemas[channel.schema_id].name  # type: ignore[union-attr]
                   for channel in reader.get_summary().channels.values()}  # type: ignore[union-attr]  # fmt: skip
        messages = [
            (channel.topic, json.loads(message.data)) for _, channel, message in reader.iter_messages()
        ]
    assert schemas["/gps"] == "foxglove.LocationFix" and schemas["/truth/pose"] == "foxglove.PoseInFrame"
    counts = Counter(topic for topic, _ in messages)
    events = _loop_events(run_dir)
    assert [m for topic, m in messages if topic == "/events"] == events  # the same records, in order
    fixes = gpxpy.parse((run_dir / "track.gpx").read_text()).tracks[0].segments[0].points
    assert counts["/gps"] == len(fixes)
    summary = json.loads((run_dir / "summary.json").read_text())
    steps = round(summary["elapsed_s"] * 10) + 1  # one tree status per tick at 10 Hz
    assert counts["/tree"] == counts["/truth/pose"] == counts["/truth/fix"] == steps
    tree = next(m for topic, m in messages if topic == "/tree")
    assert tree["nodes"][0]["name"] == "Mission" and {n["status"] for n in tree["nodes"]} <= {
        "SUCCESS", "FAILURE", "RUNNING", "INVALID"}  # fmt: skip
    assert read_mcap(run_dir / "run.mcap")[0][0] == "/events"  # mission_start at clock zero


def test_location_fixes_give_horizontal_variances_and_an_unknown_altitude(run_dir: Path) -> None:
    fixes = [(topic, m) for topic, _, m in read_mcap(run_dir / "run.mcap") if topic in ("/gps", "/truth/fix")]
    assert {topic for topic, _ in fixes} == {"/gps", "/truth/fix"}
    for topic, fix in fixes:
        east, _, _, _, north, _, _, _, up = fix["position_covariance"]
        assert fix["position_covariance_type"] == 2  # DIAGONAL_KNOWN: per-axis variances
        assert up >= 1e6 and fix["altitude"] == 0.0  # unknown, not an exact 0 m
        assert east == north and (east > 0.0 if topic == "/gps" else east == 0.0)


def test_camera_frames_are_published_as_jpeg_at_most_once_per_period() -> None:
    sink = _ListSink()
    messages = RunMessages([sink], [Waypoint(33.0, -117.0, "WP1")], camera_period_s=1.0)
    tree = py_trees.trees.BehaviourTree(py_trees.behaviours.Success(name="Only"))
    image = np.zeros((12, 16, 3), dtype=np.uint8)
    image[:, :8] = (255, 0, 0)
    for tick in range(25):  # 2.5 s of frames at 10 Hz
        t_s = tick / 10.0
        snapshot = SensorSnapshot(t_s, camera=CameraFrame(image, t_s))
        messages.on_step(StepRecord(t_s, snapshot, MotorCommand.neutral("test"), None, tree))  # type: ignore[arg-type]
    frames = [m for topic, _, m in sink.messages if topic == "/camera"]
    assert len(frames) == 3 and frames[0]["format"] == "jpeg"
    decoded = cv2.imdecode(np.frombuffer(base64.b64decode(frames[0]["data"]), np.uint8), cv2.IMREAD_COLOR)
    assert decoded.shape == (12, 16, 3) and decoded[6, 2, 2] > 200  # red stays red (BGR order on disk)


def test_a_truncated_mcap_is_a_located_error(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    path.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 10)
    with pytest.raises(BtNavError, match=r"run.mcap: cannot read as MCAP"):
        read_mcap(path)


def test_the_foxglove_websocket_advertises_every_topic() -> None:
    sink = FoxgloveSink(port=0)
    try:
        with socket.create_connection(("127.0.0.1", sink.port), timeout=5.0) as client:
            key = base64.b64encode(b"0123456789abcdef").decode()
            client.sendall(
                f"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                f"Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n".encode()
            )
            frames = _websocket_text_frames(client, 2)
    finally:
        sink.close()
    info, advertise = (json.loads(frame) for frame in frames)
    assert info["op"] == "serverInfo" and info["name"] == "bt_nav"
    assert {channel["topic"] for channel in advertise["channels"]} == set(TOPICS)


class _ListSink:
    def __init__(self) -> None:
        self.messages: list[tuple[str, int, dict[str, object]]] = []

    def write(self, topic: str, log_time_ns: int, message: dict[str, object]) -> None:
        self.messages.append((topic, log_time_ns, message))

    def close(self) -> None:
        pass


def _websocket_text_frames(client: socket.socket, count: int) -> list[str]:
    """Read the HTTP upgrade answer and then `count` unmasked text frames from a websocket server."""
    buffer = b""
    while b"\r\n\r\n" not in buffer:
        buffer += client.recv(65536)
    head, buffer = buffer.split(b"\r\n\r\n", 1)
    assert head.startswith(b"HTTP/1.1 101")
    frames: list[str] = []
    while len(frames) < count:
        while len(buffer) < 4:
            buffer += client.recv(65536)
        length, start = buffer[1] & 0x7F, 2
        if length == 126:
            length, start = int.from_bytes(buffer[2:4], "big"), 4
        elif length == 127:
            while len(buffer) < 10:
                buffer += client.recv(65536)
            length, start = int.from_bytes(buffer[2:10], "big"), 10
        while len(buffer) < start + length:
            buffer += client.recv(65536)
        frames.append(buffer[start : start + length].decode())
        buffer = buffer[start + length :]
    return frames


def test_trials_csv_numbers_waypoints_from_1_and_rounds_times_to_ms(tmp_path: Path) -> None:
    spec = TrialSpec("encinitas_low", MISSION, "encinitas", "low", repetition=0, trial=1, seed=7)
    row = WaypointRow(1, "reached", 24.999999999999503, None, 19.94612345, 30.6, False)
    outcome = TrialOutcome(spec, True, "complete", 274.99999999999403, (row,))
    lines = write_trials_csv(tmp_path / "trials.csv", [outcome]).read_text().splitlines()
    cells = dict(zip(lines[0].split(","), lines[1].split(","), strict=True))
    assert cells["waypoint"] == "1" and cells["time_on_target_s"] == "25.0" and cells["elapsed_s"] == "275.0"
    assert cells["distance_m"] == "19.94612345"  # only times are rounded


def test_a_busy_foxglove_port_is_a_plain_error_naming_the_port() -> None:
    first = FoxgloveSink(port=0)
    try:
        with pytest.raises(ConfigError, match=rf"cannot serve Foxglove on 127.0.0.1:{first.port}"):
            FoxgloveSink(port=first.port)
    finally:
        first.close()

"""SensorServerSource against FakeSensorServer: readings, staleness, hostile input, faults, close codes."""

from __future__ import annotations

import json
import logging
import socket
from collections.abc import Iterator

import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from bt_nav.clock import Clock, SimClock, WallClock
from bt_nav.drivers import sensorserver
from bt_nav.drivers.android_orientation import Mount
from bt_nav.drivers.sensorserver import MAX_MESSAGE_BYTES, SensorServerSource
from bt_nav.errors import ConfigError, DriverError
from bt_nav.testing.fake_sensorserver import ROTATION_VECTOR, FakeSensorServer
from bt_nav.testing.polling import wait_for

GOOD_FIX = {"latitude": 33.1, "longitude": -117.2, "accuracy": 4.0, "time": 1, "lastKnowLocation": False}


@pytest.fixture(autouse=True)
def quick_retries(monkeypatch: pytest.MonkeyPatch) -> None:
    """Retry and confirm faster than on the robot, so each fault test takes well under 2 s."""
    monkeypatch.setattr(sensorserver, "RECONNECT_FIRST_S", 0.05)
    monkeypatch.setattr(sensorserver, "RECONNECT_MAX_S", 0.2)
    monkeypatch.setattr(sensorserver, "CONFIRM_S", 0.2)


@pytest.fixture
def app() -> Iterator[FakeSensorServer]:
    with FakeSensorServer() as server:
        yield server


@pytest.fixture
def log_records(caplog: pytest.LogCaptureFixture) -> pytest.LogCaptureFixture:
    caplog.set_level(logging.DEBUG, logger=sensorserver.__name__)
    return caplog


def lines(caplog: pytest.LogCaptureFixture, text: str, level: int = logging.INFO) -> list[str]:
    """The source's log lines at `level` or above that contain `text`."""
    return [
        record.getMessage()
        for record in caplog.records
        if record.name == sensorserver.__name__ and record.levelno >= level and text in record.getMessage()
    ]


def started(
    app: FakeSensorServer, *, heading: bool = True, mount: Mount = "upright", clock: Clock | None = None
) -> SensorServerSource:
    """A source of the GPS (and heading) stream on `app`, started and connected to each."""
    source = SensorServerSource(app.url, gps=True, heading=heading, mount=mount, clock=clock)
    source.start()
    assert wait_for(lambda: app.clients("gps") == 1 and app.clients(ROTATION_VECTOR) == int(heading))
    return source


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def test_fixes_and_magnetic_headings_arrive(app: FakeSensorServer) -> None:
    clock = SimClock(100.0)
    source = started(app, clock=clock)
    try:
        app.push_location(33.1, -117.2, accuracy_m=4.5)
        app.push_heading(250.0, "upright", pitch_deg=5.0, roll_deg=-3.0)
        assert wait_for(lambda: source.latest_gps() is not None and source.latest_heading() is not None)
        fix = source.latest_gps()
        assert fix is not None
        assert (fix.lat_deg, fix.lon_deg, fix.accuracy_m, fix.time_s, fix.fresh) == (
            33.1,
            -117.2,
            4.5,
            100.0,
            True,
        )
        heading = source.latest_heading()
        assert heading is not None and heading.north == "magnetic" and heading.time_s == 100.0
        assert heading.heading_deg == pytest.approx(250.0, abs=1e-3)  # the app's float32 values
        assert source.latest_camera() is None
        assert source.connects == 2 and source.rejected == 0
    finally:
        source.close()


def test_flat_mount_reads_the_top_edge(app: FakeSensorServer) -> None:
    source = started(app, mount="flat")
    try:
        app.push_heading(40.0, "flat", pitch_deg=-8.0, roll_deg=12.0)
        assert wait_for(lambda: source.latest_heading() is not None)
        heading = source.latest_heading()
        assert heading is not None and heading.heading_deg == pytest.approx(40.0, abs=1e-3)
    finally:
        source.close()


def test_a_fix_turns_stale_and_a_heading_expires(app: FakeSensorServer) -> None:
    clock = SimClock()
    source = SensorServerSource(app.url, gps=True, heading=True, clock=clock, stale_after_s=2.0)
    source.start()
    try:
        assert wait_for(lambda: app.clients("gps") == 1 and app.clients(ROTATION_VECTOR) == 1)
        app.push_location(33.0, -117.0)
        app.push_heading(10.0)
        assert wait_for(lambda: source.latest_gps() is not None and source.latest_heading() is not None)
        clock.advance(2.0)
        fix = source.latest_gps()
        assert fix is not None and fix.fresh and source.latest_heading() is not None
        clock.advance(0.5)
        stale = source.latest_gps()
        assert stale is not None and not stale.fresh and (stale.lat_deg, stale.time_s) == (33.0, 0.0)
        assert source.latest_heading() is None
        app.push_location(33.5, -117.0)
        assert wait_for(lambda: (latest := source.latest_gps()) is not None and latest.fresh)
    finally:
        source.close()


HOSTILE_GPS = [
    "{bad",
    "[33.1, -117.2]",
    '"latitude"',
    json.dumps(GOOD_FIX)[:-1],
    "[" * 5000 + "]" * 5000,  # deeper than the parser's recursion
    json.dumps({**GOOD_FIX, "latitude": 91.0}),
    json.dumps({**GOOD_FIX, "longitude": -180.5}),
    json.dumps({**GOOD_FIX, "latitude": 0.0, "longitude": 0.0}),
    json.dumps({**GOOD_FIX, "latitude": "33.1"}),
    json.dumps({**GOOD_FIX, "latitude": True}),
    json.dumps({**GOOD_FIX, "accuracy": 0.0}),
    json.dumps({**GOOD_FIX, "accuracy": -3.0}),
    json.dumps({**GOOD_FIX, "accuracy": 1e9}),
    json.dumps({**GOOD_FIX, "accuracy": "NaN"}),  # how Jackson writes a NaN float
    json.dumps({key: value for key, value in GOOD_FIX.items() if key != "accuracy"}),
    json.dumps({**GOOD_FIX, "lastKnowLocation": True}),
    '{"latitude": NaN, "longitude": -117.2, "accuracy": 4.0}',
    '{"latitude": 33.1, "longitude": Infinity, "accuracy": 4.0}',
    '{"latitude": 1e400, "longitude": -117.2, "accuracy": 4.0}',
    '{"latitude": 1' + "0" * 4000 + ', "longitude": -117.2, "accuracy": 4.0}',
]
HOSTILE_ROTATION = [
    json.dumps({"values": [0.0, 0.0], "timestamp": 1, "accuracy": 3}),
    json.dumps({"values": [0.0, 0.0, 0.0, 1.0, 0.1, 0.0], "timestamp": 1, "accuracy": 3}),
    json.dumps({"values": [0.0, 0.0, 0.0, 2.0], "timestamp": 1, "accuracy": 3}),
    json.dumps({"values": [0.0, 0.0, 0.0, 0.5, 0.1], "timestamp": 1, "accuracy": 3}),
    json.dumps({"values": [0.9, 0.9, 0.9], "timestamp": 1, "accuracy": 3}),
    json.dumps({"values": ["0", 0.0, 0.0, 1.0], "timestamp": 1, "accuracy": 3}),
    json.dumps({"values": [0.0, 0.0, 0.0, 1.0], "timestamp": 1, "accuracy": 7}),
    json.dumps({"values": {"x": 0.0}, "timestamp": 1, "accuracy": 3}),
    '{"values": [NaN, 0.0, 0.0, 1.0], "timestamp": 1, "accuracy": 3}',
    "null",
]


def test_hostile_messages_are_rejected_counted_and_survived(
    app: FakeSensorServer, log_records: pytest.LogCaptureFixture
) -> None:
    source = started(app)
    try:
        app.push_location(33.0, -117.0)
        app.push_heading(45.0)
        assert wait_for(lambda: source.latest_gps() is not None and source.latest_heading() is not None)
        for message in HOSTILE_GPS:
            app.send_raw("gps", message)
        for message in HOSTILE_ROTATION:
            app.send_raw("sensor", message)
        app.send_raw("gps", json.dumps(GOOD_FIX).encode())  # a binary frame
        expected = len(HOSTILE_GPS) + len(HOSTILE_ROTATION) + 1
        assert wait_for(lambda: source.rejected == expected), source.rejected
        fix, heading = source.latest_gps(), source.latest_heading()
        assert fix is not None and fix.lat_deg == 33.0  # nothing hostile reached the robot
        assert heading is not None and heading.heading_deg == pytest.approx(45.0, abs=1e-3)
        assert source.losses == 0
        gps_lines = lines(log_records, "gps: message rejected", logging.WARNING)
        assert len(gps_lines) == 2 and "[10 rejected so far]" in gps_lines[1]  # the 1st and the 10th
        app.push_location(34.0, -117.0)
        assert wait_for(lambda: (latest := source.latest_gps()) is not None and latest.lat_deg == 34.0)
    finally:
        source.close()


def test_an_oversized_message_is_refused(
    app: FakeSensorServer, log_records: pytest.LogCaptureFixture
) -> None:
    source = started(app)
    try:
        app.push_location(33.0, -117.0)
        assert wait_for(lambda: source.latest_gps() is not None)
        app.send_raw("gps", json.dumps({**GOOD_FIX, "pad": "x" * MAX_MESSAGE_BYTES}))
        assert wait_for(lambda: source.latest_gps() is None)
        assert source.rejected == 1
        assert (
            len(lines(log_records, f"gps: lost (a message over {MAX_MESSAGE_BYTES} bytes was refused)")) == 1
        )
        assert wait_for(lambda: app.clients("gps") == 1)
    finally:
        source.close()


def test_a_closed_link_drops_readings_at_once_and_returns(
    app: FakeSensorServer, log_records: pytest.LogCaptureFixture
) -> None:
    source = started(app)
    wall = WallClock()
    try:
        app.push_location(33.0, -117.0)
        app.push_heading(45.0)
        assert wait_for(lambda: source.latest_gps() is not None and source.latest_heading() is not None)
        app.stop()  # the user stops the app's server: every client is closed with 4004
        dropped_at = wall.now()
        assert wait_for(
            lambda: source.latest_gps() is None and source.latest_heading() is None, timeout_s=0.2
        )
        assert wall.now() - dropped_at < 0.2
        assert wait_for(
            lambda: len(lines(log_records, "retry failed", logging.DEBUG)) >= 4
        )  # retries, quietly
        app.start()  # the app again, on the same port
        assert wait_for(lambda: app.clients("gps") == 1 and app.clients(ROTATION_VECTOR) == 1)
        app.push_location(33.0, -117.0)
        assert wait_for(lambda: source.latest_gps() is not None)
        assert wait_for(lambda: len(lines(log_records, "rotation vector: back after")) == 1)
        for stream in ("gps", "rotation vector"):
            lost = lines(log_records, f"{stream}: lost")
            assert lost == [
                f"SensorServer {app.url} {stream}: lost (closed by the app with 4004 server stopped: "
                "'Server stopped'); reconnecting"
            ]
            assert len(lines(log_records, f"{stream}: back after")) == 1
            assert len(lines(log_records, f"{stream}: connected")) == 1
        assert lines(log_records, "not connected") == []
        assert source.losses == 2 and source.connects == 4
    finally:
        source.close()


def test_a_link_cut_without_a_close_frame_drops_readings_at_once(
    app: FakeSensorServer, log_records: pytest.LogCaptureFixture
) -> None:
    source = started(app)
    wall = WallClock()
    try:
        app.push_location(33.0, -117.0)
        assert wait_for(lambda: source.latest_gps() is not None)
        app.drop(code=None)
        dropped_at = wall.now()
        assert wait_for(lambda: source.latest_gps() is None, timeout_s=0.2)
        assert wall.now() - dropped_at < 0.2
        assert len(lines(log_records, "gps: lost (dropped without a close frame)")) == 1
    finally:
        source.close()


def test_the_apps_close_codes_are_named_once(log_records: pytest.LogCaptureFixture) -> None:
    with FakeSensorServer(sensors=(), gps_permission=False) as app:
        source = SensorServerSource(app.url, gps=True, heading=True)
        source.start()
        try:
            assert wait_for(lambda: len(lines(log_records, "retry failed", logging.DEBUG)) >= 6)
            assert lines(log_records, "rotation vector: not connected") == [
                f"SensorServer {app.url} rotation vector: not connected (closed by the app with 4001 sensor "
                "not found: 'Sensor of type android.sensor.rotation_vector not found'); retrying"
            ]
            gps = lines(log_records, "gps: not connected")
            assert len(gps) == 1 and '4009 permission denied: "Location permission required.' in gps[0]
            assert source.connects == 0 and lines(log_records, ": connected") == []
            assert source.latest_gps() is None and source.latest_heading() is None
        finally:
            source.close()


def test_a_close_by_the_apps_user_is_named(
    app: FakeSensorServer, log_records: pytest.LogCaptureFixture
) -> None:
    source = started(app, heading=False)
    try:
        assert wait_for(lambda: len(lines(log_records, "gps: connected")) == 1)
        app.drop(4005, "Connection closed by App user")
        assert wait_for(lambda: len(lines(log_records, "gps: lost")) == 1)
        assert (
            "4005 closed by the app's user: 'Connection closed by App user'" in lines(log_records, "lost")[0]
        )
    finally:
        source.close()


def test_an_app_not_up_yet_is_retried_not_an_error(log_records: pytest.LogCaptureFixture) -> None:
    port = free_port()
    source = SensorServerSource(f"ws://127.0.0.1:{port}/", gps=True, heading=False)
    source.start()
    try:
        assert wait_for(lambda: len(lines(log_records, "retry failed", logging.DEBUG)) >= 2)
        assert len(lines(log_records, "gps: not connected (ConnectionRefusedError")) == 1
        with FakeSensorServer(port=port) as app:
            assert wait_for(lambda: app.clients("gps") == 1)
            app.push_location(33.0, -117.0)
            assert wait_for(lambda: source.latest_gps() is not None)
            assert len(lines(log_records, "gps: connected")) == 1
    finally:
        source.close()


@pytest.mark.parametrize(
    "url",
    ["", "192.168.1.20:8080", "http://192.168.1.20:8080", "ws://", "ws://:8080", "ws://phone:99999",
     "ws://phone:8080/gps", "ws://phone:8080?x=1", "ws://[::1:8080"],
)  # fmt: skip
def test_a_malformed_url_is_refused_at_start(url: str) -> None:
    source = SensorServerSource(url, gps=True, heading=True)
    with pytest.raises(DriverError, match="not a SensorServer URL") as error:
        source.start()
    assert repr(url) in str(error.value)
    source.close()


def test_bad_options_are_refused() -> None:
    with pytest.raises(ConfigError, match="gps"):
        SensorServerSource("ws://phone:8080", gps=False, heading=False)
    with pytest.raises(ConfigError, match="mount"):
        SensorServerSource("ws://phone:8080", gps=False, heading=True, mount="sideways")  # type: ignore[arg-type]


def test_close_is_quick_idempotent_and_final(app: FakeSensorServer) -> None:
    SensorServerSource(app.url, gps=True, heading=False).close()  # never started
    source = started(app)
    app.push_location(33.0, -117.0)
    assert wait_for(lambda: source.latest_gps() is not None)
    wall = WallClock()
    source.close()
    assert wall.now() < 1.0
    source.close()
    assert source.latest_gps() is None and source.latest_heading() is None
    assert wait_for(lambda: app.clients("gps") == 0 and app.clients(ROTATION_VECTOR) == 0)
    with pytest.raises(DriverError, match="closed"):
        source.start()


def close_of(app: FakeSensorServer, path: str) -> tuple[int | None, str | None]:
    """The code and reason the fake app closes a request to `path` with."""
    with connect(app.url + path, open_timeout=1.0) as client:
        try:
            client.recv(timeout=1.0)
        except ConnectionClosed as closed:
            return (closed.rcvd.code, closed.rcvd.reason) if closed.rcvd else (None, None)
    return None, None


@pytest.mark.parametrize(
    ("path", "code", "reason"),
    [
        ("/nope", 4002, "unsupported request"),
        ("/sensor/connect", 4003, "<type> param required"),
        ("/sensor/connect?type=", 4008, "No sensor specified"),
        ("/sensor/connect?type=android.sensor.light", 4001, "Sensor of type android.sensor.light not found"),
        ("/sensors/connect?types=nope", 4006, "Syntax error : nope is not valid JSON array"),
        (
            f'/sensors/connect?types=["{ROTATION_VECTOR}"]',
            4007,
            "At least two sensor types must be specified",
        ),
    ],
)
def test_the_fake_refuses_requests_as_the_app_does(
    app: FakeSensorServer, path: str, code: int, reason: str
) -> None:
    assert close_of(app, path) == (code, reason)


def test_the_fake_serves_multiple_sensors_and_the_last_known_location() -> None:
    with FakeSensorServer(sensors=(ROTATION_VECTOR, "android.sensor.accelerometer")) as app:
        types = '["android.sensor.rotation_vector","android.sensor.accelerometer"]'
        with connect(f"{app.url}/sensors/connect?types={types}") as multi, connect(f"{app.url}/gps") as gps:
            assert wait_for(lambda: app.clients(ROTATION_VECTOR) == 1 and app.clients("gps") == 1)
            app.push_heading(90.0)
            event = json.loads(multi.recv(timeout=1.0))
            assert (
                set(event) == {"values", "timestamp", "accuracy", "type"} and event["type"] == ROTATION_VECTOR
            )
            assert len(event["values"]) == 5
            app.push_location(33.0, -117.0)
            assert json.loads(gps.recv(timeout=1.0))["lastKnowLocation"] is False
            gps.send("getLastKnownLocation")
            last = json.loads(gps.recv(timeout=1.0))
            assert last["lastKnowLocation"] is True and last["latitude"] == 33.0

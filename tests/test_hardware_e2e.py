"""`bt-nav run MISSION --hardware FILE`: missions complete on a fake IOIO board through each sensor source.

A simulated robot drives on the pulses the fake board decodes (`bt_nav.testing.device_rig`); its
fixes, compass and camera reach the real drivers through fakes written from each device's public
protocol: SensorServer's JSON over WebSocket, an NMEA stream with HDT, an MJPEG-over-HTTP camera.
The board itself is reached over `socket://`, through a ser2net-like relay.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from bt_nav import geo
from bt_nav.cli.errors import ExitCode
from bt_nav.drivers.sim import SimDriver
from bt_nav.missions.loader import dump_tree, load_mission
from bt_nav.testing.device_rig import DeviceFeed, MjpegFeed, NmeaFeed, SensorServerFeed, SimulatedDevices
from bt_nav.testing.fake_ioio import FakeIoioBoard
from bt_nav.testing.fake_mjpeg import FakeMjpegServer
from bt_nav.testing.fake_nmea import FakeNmeaStream
from bt_nav.testing.fake_sensorserver import FakeSensorServer
from bt_nav.testing.tcp_serial import TcpSerialServer

ROOT = Path(__file__).parents[1]
WORLD = "encinitas"
AHEAD_M = 26.0
"""The waypoint lies this far ahead of the robot's start: 6 m to drive before the 20 m arrival radius."""


@pytest.fixture
def board() -> Iterator[FakeIoioBoard]:
    fake = FakeIoioBoard()
    fake.start()
    yield fake
    fake.stop()


@pytest.fixture
def board_url(board: FakeIoioBoard) -> Iterator[str]:
    relay = TcpSerialServer(board.port)
    yield relay.url
    relay.close()


def _sim(camera: bool = False) -> SimDriver:
    from bt_nav.clock import WallClock

    return SimDriver.for_world(WORLD, seed=0, clock=WallClock(), camera=camera)


def _mission(tmp_path: Path, sim: SimDriver, tree_from: str = "encinitas_low.yaml") -> Path:
    """One inline waypoint `AHEAD_M` ahead of the simulated robot's start, with a shipped mission's tree."""
    pose = sim.simulation.pose
    lat, lon = sim.simulation.world.frame.to_geodetic(pose.east_m, pose.north_m)
    lat, lon = geo.destination(lat, lon, pose.heading_deg, AHEAD_M)
    tree = dump_tree(load_mission(ROOT / "trees" / tree_from).tree_spec)
    path = tmp_path / "field_test.yaml"
    path.write_text(
        f"mission: {{name: field_test}}\nworld: {WORLD}\n"
        f"route: {{waypoints: [{{lat_deg: {lat}, lon_deg: {lon}, name: Gate}}]}}\n"
        "patience: {serotonin: high}\n"
        "control: {rate_hz: 10.0, time_limit_s: 40.0}\n" + tree
    )
    return path


def _hardware(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    return path


def _run(
    mission: Path, hardware: Path, out: Path, timeout_s: float = 90.0
) -> subprocess.CompletedProcess[str]:
    args = ["run", str(mission), "--hardware", str(hardware), "--no-live", "--out", str(out)]
    return subprocess.run([sys.executable, "-m", "bt_nav", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout_s)  # fmt: skip


def _drive(board: FakeIoioBoard, sim: SimDriver, feeds: list[DeviceFeed]) -> SimulatedDevices:
    devices = SimulatedDevices(sim, board, feeds)
    devices.start()
    return devices


def _assert_complete(done: subprocess.CompletedProcess[str], board: FakeIoioBoard, out: Path) -> None:
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "field_test: complete" in done.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reason"] == "complete" and summary["reached"] == 1
    assert board.pulse_us(3) in (None, 1500.0) and board.pulse_us(4) in (None, 1500.0)  # ends neutral


def _complete(
    tmp_path: Path,
    board: FakeIoioBoard,
    sim: SimDriver,
    feeds: list[DeviceFeed],
    sensors: str,
    tree_from: str = "encinitas_low.yaml",
    board_url: str | None = None,
) -> Path:
    """Run the mission on a hardware file of the board (its pty, or `board_url`) and `sensors` entries."""
    hardware = _hardware(tmp_path, f'motors: {{ioio: "{board_url or board.port}"}}\n' + sensors)
    rig = _drive(board, sim, feeds)
    try:
        done = _run(_mission(tmp_path, sim, tree_from), hardware, tmp_path / "run")
    finally:
        rig.stop()
    _assert_complete(done, board, tmp_path / "run")
    return tmp_path / "run"


def test_a_mission_completes_on_sensorserver_gps_and_compass_over_a_socket_board(
    tmp_path: Path, board: FakeIoioBoard, board_url: str
) -> None:
    sim = _sim()
    with FakeSensorServer() as phone:
        sensors = (
            f'gps: {{sensorserver: "{phone.url}"}}\n'
            f'heading: {{sensorserver: "{phone.url}", mount: upright}}\n'
        )
        _complete(tmp_path, board, sim, [SensorServerFeed(phone, "upright")], sensors, board_url=board_url)
    distance_m, _ = sim.simulation.odometry
    assert distance_m > 5.0  # the board's pulses, over socket://, moved the simulated robot


def test_a_mission_completes_on_an_nmea_gnss_compass_with_no_phone(
    tmp_path: Path, board: FakeIoioBoard
) -> None:
    sim = _sim()
    with FakeNmeaStream() as receiver:
        sensors = f'gps: {{nmea: "{receiver.url}"}}\nheading: {{nmea: "{receiver.url}"}}\n'
        _complete(tmp_path, board, sim, [NmeaFeed(receiver, "HDT")], sensors)


def test_road_following_completes_on_an_mjpeg_camera(tmp_path: Path, board: FakeIoioBoard) -> None:
    sim = _sim(camera=True)
    camera = FakeMjpegServer()
    try:
        with FakeSensorServer() as phone:
            sensors = (
                f'gps: {{sensorserver: "{phone.url}"}}\nheading: {{sensorserver: "{phone.url}"}}\n'
                f'camera: {{opencv: "{camera.url}"}}\n'
            )
            feeds: list[DeviceFeed] = [SensorServerFeed(phone), MjpegFeed(camera)]
            run = _complete(tmp_path, board, sim, feeds, sensors, "aldrich_road_following.yaml")
    finally:
        camera.stop()
    events = [json.loads(line) for line in (run / "events.jsonl").read_text().splitlines()]
    views = [json.dumps(event["state"]) for event in events if event["event"] == "view"]
    assert any("FollowSidewalk" in view and "RUNNING" in view for view in views), (
        "the camera's road was followed"
    )


def test_the_phone_app_closing_mid_mission_stops_the_motors_within_0_2_s(
    tmp_path: Path, board: FakeIoioBoard, board_url: str
) -> None:
    sim = _sim()
    phone = FakeSensorServer().start()
    hardware = _hardware(
        tmp_path,
        f"""
motors: {{ioio: "{board_url}"}}
gps: {{sensorserver: "{phone.url}"}}
heading: {{sensorserver: "{phone.url}"}}
""",
    )
    devices = _drive(board, sim, [SensorServerFeed(phone)])
    outcome: list[subprocess.CompletedProcess[str]] = []
    runner = threading.Thread(
        target=lambda: outcome.append(_run(_mission(tmp_path, sim), hardware, tmp_path / "run"))
    )
    runner.start()
    try:
        deadline = time.monotonic() + 60.0
        while board.pulse_us(3) in (None, 1500.0) and time.monotonic() < deadline:
            time.sleep(0.005)  # until the robot drives
        assert board.pulse_us(3) not in (None, 1500.0), "the robot never drove"
        phone.stop()  # the app closes every socket (4004 "Server stopped") and stops listening
        closed_s = time.monotonic()
        while board.pulse_us(3) != 1500.0 and time.monotonic() - closed_s < 1.0:
            time.sleep(0.002)
        neutral_after_s = time.monotonic() - closed_s
        time.sleep(0.5)
        still_neutral = board.pulse_us(3) == 1500.0
        phone.start()  # the app comes back on the same port: the client reconnects, the mission goes on
    finally:
        runner.join(timeout=90.0)
        devices.stop()
        phone.stop()
    assert neutral_after_s <= 0.2, f"throttle neutral {neutral_after_s:.3f} s after the app closed"
    assert still_neutral
    _assert_complete(outcome[0], board, tmp_path / "run")
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").read_text().splitlines()]
    assert {"sensor_lost", "sensor_back"} <= {event["event"] for event in events}


def test_a_hardware_file_with_a_problem_is_refused_before_anything_moves(tmp_path: Path) -> None:
    hardware = _hardware(tmp_path, 'motors: {ioio: "/dev/rfcomm0"}\ngps: {sensorserver: "http://phone:8080"}\n'
                                   'heading: {nmea: "/dev/ttyACM0"}\n')  # fmt: skip
    done = _run(_mission(tmp_path, _sim()), hardware, tmp_path / "run", timeout_s=30.0)
    assert done.returncode == ExitCode.BAD_INPUT
    assert done.stderr.strip() == (
        f"{hardware}:2:21: 'gps.sensorserver': Expected a ws:// or wss:// address with a host, "
        "actually: 'http://phone:8080'"
    )
    assert not (tmp_path / "run").exists()

"""`bt-nav phone-sim`: a simulated robot's GPS and compass reach the phone bridge; the board drives it."""

from __future__ import annotations

import re
import threading
from collections.abc import Iterator

import pytest
from typer.testing import CliRunner

from bt_nav.blackboard.command import MotorCommand
from bt_nav.blackboard.sensors import GpsFix
from bt_nav.cli.main import app
from bt_nav.cli.phone_sim import SimulatedPhone
from bt_nav.clock import SimClock, WallClock
from bt_nav.drivers.ioio import IoioBoard, IoioConfig
from bt_nav.drivers.phone import PhoneBridge, PhoneBridgeConfig
from bt_nav.drivers.robot import RobotDriver, SensorRoles
from bt_nav.drivers.sim import SimDriver
from bt_nav.errors import ConfigError
from bt_nav.testing.fake_ioio import FakeIoioBoard
from bt_nav.testing.polling import wait_for

TOKEN = "phone-sim-token"


@pytest.fixture
def clock() -> SimClock:
    return SimClock()


@pytest.fixture
def bridge(clock: SimClock) -> Iterator[PhoneBridge]:
    server = PhoneBridge(PhoneBridgeConfig(token=TOKEN, port=0), clock=clock)
    server.start()
    yield server
    server.close()


@pytest.fixture
def board() -> Iterator[FakeIoioBoard]:
    fake = FakeIoioBoard()
    fake.start()
    yield fake
    fake.stop()


def _phone(bridge: PhoneBridge, board: FakeIoioBoard, clock: SimClock) -> SimulatedPhone:
    sim = SimDriver.for_world("encinitas", seed=3, clock=clock)
    return SimulatedPhone(bridge.address, TOKEN, sim, board, IoioConfig(url=board.port), clock)


def test_fixes_and_headings_of_the_sim_robot_reach_the_bridge(
    bridge: PhoneBridge, board: FakeIoioBoard, clock: SimClock
) -> None:
    phone = _phone(bridge, board, clock)
    reference = SimDriver.for_world("encinitas", seed=3, clock=SimClock())  # the same robot, read directly
    try:
        for _ in range(12):  # to 1.2 s: the sim GPS gives its first fix at 1 s
            clock.advance(0.1)
            phone.step()
        reference.clock.sleep_until(clock.now())
        expected = reference.read()
        assert expected.gps is not None and expected.heading is not None
        last_sent = expected.heading.magnetic_deg

        def latest_arrived() -> bool:  # the bridge has taken the last heading sent, not only an earlier one
            heading = bridge.latest_heading()
            return (
                bridge.latest_gps() is not None
                and heading is not None
                and (abs(heading.heading_deg - last_sent) < 1e-4)
            )

        assert wait_for(latest_arrived)
        fix, heading = bridge.latest_gps(), bridge.latest_heading()  # before the session ends and drops them
    finally:
        phone.close()
    assert fix is not None and (fix.lat_deg, fix.lon_deg) == (expected.gps.lat_deg, expected.gps.lon_deg)
    assert heading is not None and heading.north == "magnetic"
    assert heading.heading_deg == pytest.approx(expected.heading.magnetic_deg, abs=1e-4)
    assert (phone.sent_fixes, bridge.sessions, bridge.rejected, bridge.errors) == (1, 1, 0, 0)


def test_the_robot_path_drives_the_sim_robot_and_sees_it_move(board: FakeIoioBoard, clock: SimClock) -> None:
    bridge = PhoneBridge(PhoneBridgeConfig(token=TOKEN, port=0), clock=clock)
    robot = RobotDriver(
        IoioBoard(IoioConfig(url=board.port)), SensorRoles(gps=bridge, heading=bridge), clock=clock
    )
    robot.setup()  # opens the board and starts the bridge
    phone = _phone(bridge, board, clock)
    try:
        robot.command(MotorCommand(1700, 1500, "test"))
        assert wait_for(lambda: board.pulse_us(3) == 1700.0)
        fixes = []
        for _ in range(40):  # 4 s at full throttle
            sent, before = phone.sent_fixes, bridge.latest_gps()
            phone.step()
            if phone.sent_fixes > sent:  # let the bridge take the fix before the robot reads
                assert wait_for(lambda before=before: bridge.latest_gps() not in (None, before))
            clock.advance(0.1)
            robot.command(MotorCommand(1700, 1500, "test"))
            gps = robot.read().gps
            if gps is not None and gps.fresh:
                fixes.append(gps)
    finally:
        robot.close()
        phone.close()
    distance_m, _ = phone.sim.simulation.odometry
    assert distance_m > 2.0  # the board's throttle moved the simulated robot
    assert len(fixes) >= 2 and fixes[0] != fixes[-1]


def test_the_phone_reconnects_when_the_bridge_restarts(board: FakeIoioBoard, clock: SimClock) -> None:
    first = PhoneBridge(PhoneBridgeConfig(token=TOKEN, port=0), clock=clock)
    first.start()
    phone = _phone(first, board, clock)
    second = PhoneBridge(PhoneBridgeConfig(token=TOKEN, port=first.address[1]), clock=clock)
    try:
        phone.step()
        assert phone.connected and wait_for(lambda: first.connected)
        first.close()  # the laptop's bt-nav run ends; the next one listens on the same port
        second.start()
        for _ in range(30):  # 3 s: the hang-up is noticed, the phone waits 0.5 s and reconnects
            clock.advance(0.1)
            phone.step()
            wait_for(
                lambda: not phone.connected or second.connected, timeout_s=0.2
            )  # wall time for the sockets
        assert wait_for(lambda: second.latest_gps() is not None)
    finally:
        phone.close()
        second.close()
    assert second.sessions == 1 and second.errors == 0


def test_cli_streams_to_a_bridge_and_names_the_board() -> None:
    server = PhoneBridge(PhoneBridgeConfig(token=TOKEN, port=0), clock=WallClock())
    server.start()
    fixes: list[GpsFix] = []

    def fix_seen() -> bool:
        fix = server.latest_gps()
        if fix is not None:
            fixes.append(fix)
        return fix is not None

    watcher = threading.Thread(target=wait_for, args=(fix_seen, 10.0), daemon=True)
    watcher.start()  # while the command runs: its session's fix is dropped when the command ends
    try:
        args = ["phone-sim", "--port", str(server.address[1]), "--token", TOKEN, "--duration-s", "1.3"]
        result = CliRunner().invoke(app, args)
        watcher.join(timeout=10.0)
        assert wait_for(lambda: server.latest_gps() is None)
        sessions, rejected = server.sessions, server.rejected
    finally:
        server.close()
    assert result.exit_code == 0, result.output
    assert "simulated IOIO board on /dev/" in result.output
    assert re.search(r"sent [1-9]\d* fixes", result.output)
    assert fixes and fixes[0].lat_deg == pytest.approx(33.0337, abs=0.001)
    assert (sessions, rejected) == (1, 0)


def test_cli_bad_token_is_a_config_error() -> None:
    result = CliRunner().invoke(app, ["phone-sim", "--port", "5760", "--token", "short"])
    assert isinstance(result.exception, ConfigError)  # the CLI prints it as one line, exit 2
    assert "--token of 8..64 bytes, actually: 5" in str(result.exception)

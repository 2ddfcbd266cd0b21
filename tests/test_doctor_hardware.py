"""`bt-nav doctor --hardware FILE`: the board and each sensor source's first reading, motors left neutral.

The shipped `hardware/paper_robot.yaml` is checked with its addresses pointed at fakes of the IOIO
board (over `socket://`), the SensorServer app and an MJPEG camera app.
"""

from __future__ import annotations

import re
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from bt_nav.cli.main import app
from bt_nav.errors import ConfigError
from bt_nav.testing.fake_ioio import FakeIoioBoard
from bt_nav.testing.fake_mjpeg import FakeMjpegServer
from bt_nav.testing.fake_sensorserver import FakeSensorServer
from bt_nav.testing.tcp_serial import TcpSerialServer

ROOT = Path(__file__).parents[1]
FIX = (33.0340, -117.2815)


@pytest.fixture
def board() -> Iterator[FakeIoioBoard]:
    fake = FakeIoioBoard()
    fake.start()
    for pin in (42, 43, 44):
        fake.set_sonar_inches(pin, 100.0)
    yield fake
    fake.stop()


def _paper_robot_on(tmp_path: Path, board_url: str, phone_url: str, camera_url: str) -> Path:
    """The shipped paper robot's file with its addresses replaced by the fakes'."""
    text = (ROOT / "hardware" / "paper_robot.yaml").read_text()
    text = text.replace("/dev/rfcomm0", board_url).replace("ws://192.168.1.20:8080", phone_url)
    text = text.replace("http://192.168.1.20:8081/video", camera_url)
    path = tmp_path / "paper_robot.yaml"
    path.write_text(text)
    return path


def _stream(stop: threading.Event, phone: FakeSensorServer, camera: FakeMjpegServer) -> None:
    """The phone streams a fix, a compass heading and camera frames until stopped, as the apps do."""
    frame = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    while not stop.wait(0.05):
        phone.push_location(*FIX, accuracy_m=4.0)
        phone.push_heading(90.0, "upright")
        camera.push(frame)


def test_doctor_prints_each_sources_first_reading_and_leaves_neutral(
    tmp_path: Path, board: FakeIoioBoard
) -> None:
    relay, camera = TcpSerialServer(board.port), FakeMjpegServer()
    stop = threading.Event()
    with FakeSensorServer() as phone:
        streamer = threading.Thread(target=_stream, args=(stop, phone, camera), daemon=True)
        streamer.start()
        try:
            hardware = _paper_robot_on(tmp_path, relay.url, phone.url, camera.url)
            result = CliRunner().invoke(app, ["doctor", "--hardware", str(hardware)])
        finally:
            stop.set()
            streamer.join()
            camera.stop()
            relay.close()
    assert result.exit_code == 0, result.output
    assert "firmware IOIO0506" in result.output
    assert re.search(r"sonars \(in\): left 100\.\d, centre 100\.\d, right 100\.\d", result.output)
    assert f"gps (sensorserver {phone.url}): {FIX[0]:.6f}, {FIX[1]:.6f} ±4.0 m" in result.output
    assert re.search(r"heading \(sensorserver .*\): (89\.\d|90\.\d)° from magnetic north", result.output)
    assert f"camera (opencv {camera.url}): 160x120 frame" in result.output
    assert "motors neutral; board closed" in result.output
    throttle = [sample.pulse_us for sample in board.pwm_log if sample.pin == 3]
    assert throttle and set(throttle) <= {1500.0, None}  # never anything but neutral, and off at the end


def test_doctor_names_a_source_that_gives_nothing_and_exits_1(tmp_path: Path, board: FakeIoioBoard) -> None:
    relay, camera = TcpSerialServer(board.port), FakeMjpegServer()
    with FakeSensorServer() as phone:  # the app is up but the phone has no fix and no frames yet
        try:
            hardware = _paper_robot_on(tmp_path, relay.url, phone.url, camera.url)
            result = CliRunner().invoke(app, ["doctor", "--hardware", str(hardware), "--timeout", "0.5"])
        finally:
            camera.stop()
            relay.close()
    assert result.exit_code == 1
    assert "gps (sensorserver" in result.output and "no reading within 0.5 s" in result.output
    assert "no reading from: gps, heading, camera" in result.output


def test_doctor_needs_one_of_port_or_hardware() -> None:
    result = CliRunner().invoke(app, ["doctor"])
    assert isinstance(result.exception, ConfigError)  # main() prints it as one line and exits 2
    assert "exactly one of --port URL (a board alone) or --hardware FILE" in str(result.exception)


def test_doctor_checks_an_ardupilot_rover_and_leaves_it_disarmed(tmp_path: Path) -> None:
    from bt_nav.testing.fake_ardupilot import FakeArduPilotRover
    from bt_nav.testing.fake_ardupilot_model import RoverAutopilot

    rover = RoverAutopilot()
    shipped = (ROOT / "hardware" / "ardupilot_rover.yaml").read_text()
    with FakeArduPilotRover(rover) as fake:
        hardware = tmp_path / "rover.yaml"
        hardware.write_text(shipped.replace("mavlink: /dev/ttyACM0", f'mavlink: "{fake.url}"'))
        result = CliRunner().invoke(app, ["doctor", "--hardware", str(hardware)])
        overrides = [
            (m.fields["chan3_raw"], m.fields["chan1_raw"]) for m in fake.received("RC_CHANNELS_OVERRIDE")
        ]
    assert result.exit_code == 0, result.output
    assert re.search(
        r"autopilot on tcp:127\.0\.0\.1:\d+: ARDUPILOTMEGA GROUND_ROVER, firmware ", result.output
    )
    assert "mode MANUAL, armed: arming checks passed" in result.output
    assert re.search(r"rangefinders \(m\): left [\d.]+|inf", result.output)
    assert re.search(
        r"override: throttle ch3 1500 µs, steering ch1 1500 µs, read back from RC_CHANNELS", result.output
    )
    assert "gps (the autopilot's): " in result.output and "from true north" in result.output
    assert "overrides released; vehicle disarmed" in result.output
    assert (
        overrides and set(overrides[:-1]) == {(1500, 1500)} and overrides[-1] == (0, 0)
    )  # only ever neutral
    assert not rover.armed


def test_doctor_prints_why_an_autopilot_refused_to_arm(tmp_path: Path) -> None:
    from bt_nav.testing.fake_ardupilot import FakeArduPilotRover
    from bt_nav.testing.fake_ardupilot_model import RoverAutopilot

    with FakeArduPilotRover(RoverAutopilot(refuse_arming="Throttle below failsafe")) as fake:
        hardware = tmp_path / "rover.yaml"
        hardware.write_text(f'motors: {{mavlink: "{fake.url}"}}\ngps: mavlink\nheading: mavlink\n')
        result = CliRunner().invoke(app, ["doctor", "--hardware", str(hardware)])
        overrides = fake.received("RC_CHANNELS_OVERRIDE")
    assert result.exit_code == 1
    assert "arming refused:" in result.output and "Throttle below failsafe" in result.output
    assert [(m.fields["chan3_raw"], m.fields["chan1_raw"]) for m in overrides] in ([], [(0, 0)])

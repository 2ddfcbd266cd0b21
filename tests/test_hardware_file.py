"""Hardware files: the located reader, `validate`, `schema hardware`, the shorthand flags, shared sources."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from bt_nav.cli.tree import register
from bt_nav.clock import SimClock
from bt_nav.drivers.hardware import ioio_config, mavlink_config, robot_driver, sensor_roles
from bt_nav.drivers.hardware_file import (
    BridgeStream,
    MavlinkMotors,
    NmeaCompass,
    NmeaStream,
    SensorServerCompass,
    hardware_json_schema,
    load_hardware,
    shorthand_hardware,
)
from bt_nav.errors import ConfigError, HardwareLoadError
from bt_nav.settings import RunSettings
from bt_nav.trial import robot_hardware

ROOT = Path(__file__).parents[1]
SHIPPED = sorted((ROOT / "hardware").glob("*.yaml"))
PHONE = "ws://192.168.1.20:8080"
BOARD = "motors: {ioio: /dev/rfcomm0}\n"
RECEIVER = "gps: {nmea: /dev/x}\n"
COMPASS = "heading: {nmea: /dev/x}\n"
GOOD = BOARD + f'gps: {{sensorserver: "{PHONE}"}}\nheading: {{sensorserver: "{PHONE}"}}\n'

MALFORMED = {
    "unknown kind": (BOARD + 'gps: {sensorsrever: "ws://p:8080"}\n' + COMPASS,
                     "2:6: 'gps': unknown source kind 'sensorsrever' (did you mean 'sensorserver'?); known: "
                     "sensorserver, nmea, gpsd, bridge"),
    "not a websocket": (BOARD + 'gps: {sensorserver: "http://p:8080"}\n' + COMPASS,
                        "2:21: 'gps.sensorserver': Expected a ws:// or wss:// address with a host, actually: "
                        "'http://p:8080'"),
    "bad mount": (BOARD + RECEIVER + 'heading: {sensorserver: "ws://p:1", mount: sideways}\n',
                  "3:44: 'heading.mount': Input should be 'upright' or 'flat', actually: 'sideways'"),
    "misspelt pin": ("motors: {ioio: /dev/rfcomm0, throtle_pin: 3}\n" + RECEIVER + COMPASS,
                     "1:30: unknown key 'motors.throtle_pin' (did you mean 'throttle_pin'?)"),
    "pin out of range": ("motors: {ioio: /dev/rfcomm0, steering_pin: 99}\n" + RECEIVER + COMPASS,
                         "1:44: 'motors.steering_pin': Input should be less than 49"),
    "no heading": (BOARD + RECEIVER, "1:1: missing required key 'heading'"),
    "camera kind": (BOARD + RECEIVER + COMPASS + "camera: {webcam: 0}\n",
                    "4:9: 'camera': Expected a mapping that names a kind of source (opencv, bridge), "
                    "actually: ['webcam']"),
    "misspelt top key": (GOOD + "sonr: ioio\n", "4:1: unknown key 'sonr' (did you mean 'sonar'?)"),
    "short token": (BOARD + 'gps: {bridge: "0.0.0.0:5760", token: abc}\n' + COMPASS,
                    "2:38: 'gps.token': Expected a token of 8..64 bytes, actually: 3"),
    "yaml 1.1 boolean": (GOOD + "sonar: no\n", "4:8: "),
}  # fmt: skip
"""Ten malformed files: each gives exactly one located line, beginning with this `line:col: message`."""


@pytest.fixture
def app() -> typer.Typer:
    app = typer.Typer()
    register(app)
    app.command("noop")(lambda: None)  # a second command keeps the others named subcommands
    return app


def _write(tmp_path: Path, text: str, name: str = "robot.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_shipped_hardware_files_validate(app: typer.Typer) -> None:
    assert len(SHIPPED) >= 2
    result = CliRunner().invoke(app, ["validate", *map(str, SHIPPED)])
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines() == [f"{path}: ok" for path in SHIPPED]


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_a_malformed_hardware_file_gives_one_located_line_and_exit_2(
    app: typer.Typer, tmp_path: Path, case: str
) -> None:
    text, expected = MALFORMED[case]
    path = _write(tmp_path, text)
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{path}:{expected}"), lines[0]


def test_the_keys_of_the_issue_work_exactly_as_written(tmp_path: Path) -> None:
    hardware = load_hardware(
        _write(
            tmp_path,
            """
motors: {ioio: "socket://127.0.0.1:4545"}      # any pyserial URL: /dev/rfcomm0, socket://, loop://
gps: {sensorserver: "ws://192.168.1.20:8080"}
heading: {sensorserver: "ws://192.168.1.20:8080", mount: upright}   # upright | flat
camera: {opencv: "http://192.168.1.20:8081/video"}                # optional
""",
        )
    )
    assert ioio_config(hardware.motors).url == "socket://127.0.0.1:4545"
    assert hardware.sonar_source == "ioio"  # the board's sonars unless the file says otherwise
    assert isinstance(hardware.heading, SensorServerCompass) and hardware.heading.mount == "upright"
    assert hardware.camera is not None and hardware.camera.opencv == "http://192.168.1.20:8081/video"


def test_entries_naming_the_same_source_share_one_client(tmp_path: Path) -> None:
    hardware = load_hardware(_write(tmp_path, GOOD + 'camera: {opencv: "0"}\n'))
    roles = sensor_roles(hardware, SimClock())
    assert roles.gps is roles.heading and roles.camera is not roles.gps
    assert len(roles.sources) == 2
    driver = robot_driver(hardware, SimClock())  # builds without opening anything
    assert driver is not None


def test_the_board_settings_beside_the_url_reach_the_board(tmp_path: Path) -> None:
    hardware = load_hardware(
        _write(tmp_path, GOOD.replace("{ioio: /dev/rfcomm0}", "{ioio: /dev/rfcomm0, throttle_pin: 7}"))
    )
    config = ioio_config(hardware.motors)
    assert (config.url, config.throttle_pin, config.steering_pin) == ("/dev/rfcomm0", 7, 4)


def test_shorthand_flags_make_the_same_model() -> None:
    phone_only = shorthand_hardware("/dev/rfcomm0", "0.0.0.0:5760", "secret-token", None)
    assert (
        phone_only.gps
        == phone_only.heading
        == phone_only.camera
        == BridgeStream(bridge="0.0.0.0:5760", token="secret-token")
    )
    nmea_only = shorthand_hardware("/dev/rfcomm0", None, None, "/dev/ttyUSB0")
    assert nmea_only.gps == NmeaStream(nmea="/dev/ttyUSB0")
    assert nmea_only.heading == NmeaCompass(nmea="/dev/ttyUSB0")  # a GNSS compass's HDT/THS
    both = shorthand_hardware("/dev/rfcomm0", "0.0.0.0:5760", "secret-token", "/dev/ttyUSB0")
    assert isinstance(both.gps, NmeaStream) and isinstance(both.heading, BridgeStream)
    with pytest.raises(ConfigError, match="needs a GPS/compass source"):
        shorthand_hardware("/dev/rfcomm0", None, None, None)
    with pytest.raises(ConfigError, match="--phone must be HOST:PORT with --phone-token set"):
        shorthand_hardware("/dev/rfcomm0", "phone", "secret-token", None)


def test_a_hardware_file_and_shorthand_flags_together_are_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, GOOD)
    with pytest.raises(ConfigError, match="drop --port"):
        robot_hardware(RunSettings(hardware=path, port="/dev/rfcomm0"))
    assert robot_hardware(RunSettings()) is None  # the simulator
    assert robot_hardware(RunSettings(hardware=path)) == load_hardware(path)


def test_a_missing_or_empty_hardware_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_hardware(tmp_path / "nowhere.yaml")
    with pytest.raises(HardwareLoadError, match="expected a mapping"):
        load_hardware(_write(tmp_path, "- a list\n"))


def test_schema_hardware_describes_every_kind(app: typer.Typer) -> None:
    result = CliRunner().invoke(app, ["schema", "hardware"])
    assert result.exit_code == 0
    schema = json.loads(result.stdout)
    assert {"motors", "sonar", "gps", "heading", "camera"} <= set(schema["properties"])
    assert {"SensorServerCompass", "NmeaCompass", "OpenCvCamera", "IoioMotors"} <= set(schema["$defs"])


def test_shipped_hardware_schema_is_up_to_date() -> None:
    shipped = json.loads((ROOT / "docs" / "hardware.schema.json").read_text())
    assert shipped == hardware_json_schema(), "regenerate: bt-nav schema hardware > docs/hardware.schema.json"


def test_the_mavlink_keys_work_exactly_as_written(tmp_path: Path) -> None:
    hardware = load_hardware(
        _write(
            tmp_path,
            """
motors: {mavlink: "tcp:127.0.0.1:5760"}   # pymavlink connection strings: tcp:, udpin:0.0.0.0:14550

gps: mavlink
heading: mavlink
sonar: mavlink
""",
        )
    )
    assert isinstance(hardware.motors, MavlinkMotors)
    config = mavlink_config(hardware.motors)
    assert (config.url, config.steering_channel, config.throttle_channel) == ("tcp:127.0.0.1:5760", 1, 3)
    assert (hardware.gps, hardware.heading, hardware.sonar_source) == ("mavlink", "mavlink", "mavlink")
    roles = robot_driver(hardware, SimClock())._sensors  # the autopilot is board, GPS, compass and sonar
    assert roles.gps is roles.heading is roles.sonar
    assert (
        load_hardware(
            _write(tmp_path, 'motors: {mavlink: "udpin:0.0.0.0:14550"}\ngps: mavlink\nheading: mavlink\n')
        ).sonar_source
        == "mavlink"
    )


AUTOPILOT = 'motors: {mavlink: "tcp:x:5760"}\n'
AUTOPILOT_SENSORS = "gps: mavlink\nheading: mavlink\n"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (BOARD + "gps: mavlink\n" + COMPASS,
         "2:6: 'gps': `gps: mavlink` needs `motors: {mavlink: ...}`, actually: ioio"),
        (AUTOPILOT + AUTOPILOT_SENSORS + "sonar: ioio\n",
         "4:8: 'sonar': `sonar: ioio` needs `motors: {ioio: ...}`, actually: mavlink"),
        ('motors: {mavlink: "http://x"}\n' + AUTOPILOT_SENSORS, "1:19: 'motors.mavlink': Expected tcp:"),
        ('motors: {mavlink: "tcp:x:5760", steering_channel: 3}\n' + AUTOPILOT_SENSORS,
         "1:9: 'motors': Expected different steering and throttle channels, both are 3"),
        ("motors: {ardupilot: /dev/ttyACM0}\n" + AUTOPILOT_SENSORS,
         "1:9: 'motors': Expected a mapping that names a kind of source (ioio, mavlink)"),
        ("motors: {mavlnk: /dev/ttyACM0}\n" + AUTOPILOT_SENSORS,
         "1:9: 'motors': unknown source kind 'mavlnk' (did you mean 'mavlink'?)"),
        (BOARD + "gps: phone\n" + COMPASS,
         "2:6: 'gps': Expected a mapping that names a kind of source or 'mavlink'"),
    ],
)  # fmt: skip
def test_an_autopilot_entry_with_a_problem_is_one_located_line(
    app: typer.Typer, tmp_path: Path, text: str, expected: str
) -> None:
    path = _write(tmp_path, text)
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 2
    assert len(result.stderr.splitlines()) == 1 and result.stderr.startswith(f"{path}:{expected}"), (
        result.stderr
    )

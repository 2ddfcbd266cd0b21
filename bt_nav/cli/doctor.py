"""`bt-nav doctor`: check a robot's board and sensor sources end to end, leaving the motors neutral.

`--port URL` checks an IOIO board alone; `--hardware FILE` checks the board a hardware file names (an
IOIO board, or an ArduPilot autopilot: `bt_nav.cli.doctor_autopilot`) and then each sensor source it
names, printing the first reading of each (or that none came in time).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, TypeVar

import typer

from bt_nav.errors import DriverError

if TYPE_CHECKING:
    from bt_nav.clock import Clock
    from bt_nav.drivers.hardware_file import HardwareFile
    from bt_nav.drivers.ioio import IoioBoard
    from bt_nav.drivers.robot import SensorRoles
    from bt_nav.drivers.sources import SensorSource

_POLL_S = 0.05
T = TypeVar("T")


def first_reading(read: Callable[[], T | None], timeout_s: float) -> T | None:
    """Poll `read` until it gives a reading or `timeout_s` wall seconds pass (None then)."""
    waiter = threading.Event()
    for _ in range(max(1, round(timeout_s / _POLL_S))):
        reading = read()
        if reading is not None:
            return reading
        waiter.wait(_POLL_S)
    return read()


def doctor(port: str, timeout_s: float = 5.0, sonar: bool = True) -> None:
    """Connect to the IOIO board on `port`, print its ids, sonar ranges and a PWM round trip.

    Outputs are commanded to neutral (1500 µs) for the round trip and the board is soft-closed
    at the end, whatever happens.

    Args:
        port: pyserial URL of the board (`/dev/ttyACM0`, `/dev/rfcomm0`, `socket://...`).
        timeout_s: How long to wait for the board's greeting, in seconds.
        sonar: Whether to wait for the board's sonar readings.

    Raises:
        typer.Exit: With code 1 when the board cannot be reached or does not answer.
    """
    from bt_nav.drivers.ioio import IoioBoard, IoioConfig

    _check_board(IoioBoard(IoioConfig(url=port, handshake_timeout_s=timeout_s)), sonar)


def _check_board(board: IoioBoard, sonar: bool) -> None:
    try:
        ids = board.open()
        typer.echo(
            f"board on {board.port}: hardware {ids.hardware}, bootloader {ids.bootloader}, "
            f"firmware {ids.firmware} (interface IOIO0005 supported)"
        )
        if sonar:
            reading = first_reading(board.sonar_inches, timeout_s=1.0)
            if reading is None:
                typer.echo("sonars: no analog report within 1 s")
            else:
                typer.echo(
                    f"sonars (in): left {reading.left_in:.1f}, centre {reading.centre_in:.1f}, "
                    f"right {reading.right_in:.1f}"
                )
        board.set_pulses(1500, 1500)
        round_trip_s = board.sync()
        throttle_us, steering_us = board.commanded_us
        typer.echo(
            f"PWM: throttle {throttle_us} µs, steering {steering_us} µs, "
            f"acknowledged by SYNC in {1000 * round_trip_s:.1f} ms"
        )
    except DriverError as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(code=1) from None
    finally:
        board.close()
    typer.echo("motors neutral; board closed")


def doctor_hardware(path: Path, timeout_s: float = 5.0) -> None:
    """Check the board of a hardware file (an IOIO board, or an autopilot), then each sensor source.

    Raises:
        typer.Exit: With code 1 when the board or a source gives nothing within `timeout_s`.
    """
    from bt_nav.clock import WallClock
    from bt_nav.drivers.hardware import ioio_config, mavlink_config
    from bt_nav.drivers.hardware_file import MavlinkMotors, load_hardware
    from bt_nav.drivers.ioio import IoioBoard

    hardware = load_hardware(path)
    clock = WallClock()
    motors = hardware.motors
    if isinstance(motors, MavlinkMotors):
        from bt_nav.cli.doctor_autopilot import checked_autopilot
        from bt_nav.drivers.mavlink_vehicle import MavlinkVehicle

        autopilot = mavlink_config(motors).model_copy(update={"connect_timeout_s": timeout_s})
        with checked_autopilot(MavlinkVehicle(autopilot, clock=clock), timeout_s) as vehicle:
            _check_sources(hardware, clock, timeout_s, vehicle)
        return
    config = ioio_config(motors).model_copy(update={"handshake_timeout_s": timeout_s})
    _check_board(IoioBoard(config), sonar=hardware.sonar_source == "ioio")
    _check_sources(hardware, clock, timeout_s)


def _check_sources(
    hardware: HardwareFile, clock: Clock, timeout_s: float, autopilot: SensorSource | None = None
) -> None:
    """Start each sensor source, print its first reading, close it; exit 1 if one gave nothing."""
    from bt_nav.drivers.hardware import address, sensor_roles
    from bt_nav.drivers.hardware_file import Entry

    roles = sensor_roles(hardware, clock, autopilot)
    entries = {"gps": hardware.gps, "heading": hardware.heading, "camera": hardware.camera}
    names = {
        role: "{} {}".format(*address(entry)) if isinstance(entry, Entry) else "the autopilot's"
        for role, entry in entries.items()
        if entry is not None
    }
    try:
        for source in roles.sources:
            source.start()
        silent = [role for role in names if not _report(role, names[role], roles, timeout_s)]
    except DriverError as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(code=1) from None
    finally:
        for source in roles.sources:
            source.close()
    if silent:
        typer.echo(f"no reading from: {', '.join(silent)}", err=True)
        raise typer.Exit(code=1)


def _report(role: str, name: str, roles: SensorRoles, timeout_s: float) -> bool:
    """Print the first reading of one role (True) or that none came within `timeout_s` (False)."""
    from bt_nav import geo

    if role == "gps" and roles.gps is not None:
        fix = first_reading(roles.gps.latest_gps, timeout_s)
        text = None if fix is None else f"{fix.lat_deg:.6f}, {fix.lon_deg:.6f} ±{fix.accuracy_m:.1f} m"
    elif role == "heading" and roles.heading is not None:
        reading = first_reading(roles.heading.latest_heading, timeout_s)
        text = (
            None
            if reading is None
            else f"{geo.wrap_360(reading.heading_deg):.1f}° from {reading.north} north"
        )
    elif roles.camera is not None:
        frame = first_reading(roles.camera.latest_camera, timeout_s)
        text = None if frame is None else "{1}x{0} frame".format(*frame.image_rgb.shape)
    else:
        text = None
    typer.echo(f"{role} ({name}): {text if text is not None else f'no reading within {timeout_s:g} s'}")
    return text is not None


def register(app: typer.Typer) -> None:
    """Add the `doctor` command to `app`."""

    @app.command("doctor")
    def doctor_command(
        port: Annotated[str | None, typer.Option("--port", help="pyserial URL of the IOIO board.")] = None,
        hardware: Annotated[
            Path | None, typer.Option("--hardware", help="Hardware file: the board and every sensor source.")
        ] = None,
        timeout_s: Annotated[
            float,
            typer.Option("--timeout", help="Seconds to wait for the board's greeting and each reading."),
        ] = 5.0,
    ) -> None:
        """Check the board (ids, sonars, a PWM round trip) and each sensor source; leaves motors neutral."""
        from bt_nav.errors import ConfigError

        if (port is None) == (hardware is None):
            raise ConfigError("doctor needs exactly one of --port URL (a board alone) or --hardware FILE")
        if hardware is not None:
            doctor_hardware(hardware, timeout_s)
        else:
            assert port is not None
            doctor(port, timeout_s)

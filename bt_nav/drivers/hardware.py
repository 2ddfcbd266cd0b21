"""A hardware file made into the robot's driver: the motor board and one source per sensor role.

Entries that name the same source (the same kind and address, as SensorServer for both GPS and
heading) share one client, so each app or receiver is connected to once.
"""

from __future__ import annotations

import dataclasses

from bt_nav.clock import Clock
from bt_nav.drivers.hardware_file import (
    AUTOPILOT,
    BridgeStream,
    Entry,
    GpsdCompass,
    GpsdStream,
    HardwareFile,
    IoioMotors,
    MavlinkMotors,
    NmeaCompass,
    NmeaStream,
    OpenCvCamera,
    SensorServerCompass,
    SensorServerStream,
)
from bt_nav.drivers.ioio import IoioBoard
from bt_nav.drivers.ioio_config import IoioConfig
from bt_nav.drivers.mavlink_config import MavlinkConfig
from bt_nav.drivers.mavlink_vehicle import MavlinkVehicle
from bt_nav.drivers.robot import IoioSonars, RobotDriver, SensorRoles
from bt_nav.drivers.sources import SensorSource

Address = tuple[str, str]
"""A source as (kind, address): entries with the same one share a client."""
_Compass = SensorServerCompass | NmeaCompass | GpsdCompass
"""The heading entries that take an `offset_deg`."""


def robot_driver(hardware: HardwareFile, clock: Clock) -> RobotDriver:
    """The robot of a hardware file, on the control loop's clock (nothing is opened until `setup()`)."""
    heading = hardware.heading
    offset_deg = heading.offset_deg if isinstance(heading, _Compass) else 0.0
    board = motor_board(hardware, clock)
    roles = sensor_roles(hardware, clock, board if isinstance(board, MavlinkVehicle) else None)
    sonar = hardware.sonar_source
    if sonar == "ioio":
        assert isinstance(board, IoioBoard), "the file's validation pairs ioio sonars with an IOIO board"
        roles = dataclasses.replace(roles, sonar=IoioSonars(board))
    elif sonar == AUTOPILOT:
        assert isinstance(board, MavlinkVehicle), "the file's validation pairs mavlink with an autopilot"
        roles = dataclasses.replace(roles, sonar=board)
    motors = hardware.motors
    navigator: MavlinkVehicle | None = None
    if (
        isinstance(board, MavlinkVehicle)
        and isinstance(motors, MavlinkMotors)
        and motors.navigation == "autopilot"
    ):
        navigator = board
    return RobotDriver(board, roles, clock=clock, heading_offset_deg=offset_deg, navigator=navigator)


def motor_board(hardware: HardwareFile, clock: Clock) -> IoioBoard | MavlinkVehicle:
    """The motor board the file names, not yet opened."""
    motors = hardware.motors
    if isinstance(motors, MavlinkMotors):
        return MavlinkVehicle(mavlink_config(motors), clock=clock)
    return IoioBoard(ioio_config(motors), clock=clock)


def ioio_config(motors: IoioMotors) -> IoioConfig:
    """The IOIO board's settings: the motors entry's URL, pins and pulses."""
    return IoioConfig(url=motors.ioio, **motors.model_dump(exclude={"ioio"}))


def mavlink_config(motors: MavlinkMotors) -> MavlinkConfig:
    """The autopilot's settings: the motors entry's connection string, channels and options."""
    return MavlinkConfig(url=motors.mavlink, **motors.model_dump(exclude={"mavlink", "navigation"}))


def address(entry: Entry) -> Address:
    """The kind of source an entry names and its address."""
    return entry.KIND, str(getattr(entry, entry.KIND))


def sensor_roles(hardware: HardwareFile, clock: Clock, autopilot: SensorSource | None = None) -> SensorRoles:
    """One source per distinct address, each given the roles the file names it for.

    Entries that say `mavlink` are the `autopilot` itself (a `MavlinkVehicle`, which is also the board).
    """
    entries = {"gps": hardware.gps, "heading": hardware.heading, "camera": hardware.camera}
    groups: dict[Address, dict[str, Entry]] = {}
    for role, entry in entries.items():
        if isinstance(entry, Entry):
            groups.setdefault(address(entry), {})[role] = entry
    made = {where: _source(roles, clock) for where, roles in groups.items()}

    def source(role: str) -> SensorSource | None:
        entry = entries[role]
        if entry == AUTOPILOT:
            assert autopilot is not None, "the file's validation pairs mavlink sensors with an autopilot"
            return autopilot
        return made[address(entry)] if isinstance(entry, Entry) else None

    return SensorRoles(gps=source("gps"), heading=source("heading"), camera=source("camera"))


def _source(roles: dict[str, Entry], clock: Clock) -> SensorSource:
    """The client for one source, serving `roles` (role name -> that role's entry)."""
    from bt_nav.drivers.nmea import NmeaGpsReader

    entry = next(iter(roles.values()))
    if isinstance(entry, SensorServerStream):
        from bt_nav.drivers.sensorserver import SensorServerSource

        compass = roles.get("heading")
        mount = compass.mount if isinstance(compass, SensorServerCompass) else "upright"
        return SensorServerSource(
            entry.sensorserver,
            gps="gps" in roles,
            heading="heading" in roles,
            mount=mount,
            clock=clock,
            stale_after_s=entry.stale_after_s,
        )
    if isinstance(entry, NmeaStream):
        return NmeaGpsReader(
            entry.nmea, clock=clock, baudrate=entry.baudrate, stale_after_s=entry.stale_after_s
        )
    if isinstance(entry, GpsdStream):
        return NmeaGpsReader(entry.gpsd, clock=clock, gpsd_watch=True, stale_after_s=entry.stale_after_s)
    if isinstance(entry, BridgeStream):
        from bt_nav.drivers.phone import PhoneBridge, PhoneBridgeConfig

        host, _, port = entry.bridge.rpartition(":")
        return PhoneBridge(PhoneBridgeConfig(token=entry.token, host=host, port=int(port)), clock=clock)
    assert isinstance(entry, OpenCvCamera), f"a source kind without a client: {type(entry).__name__}"
    from bt_nav.drivers.opencv_camera import OpenCvCamera as OpenCvCameraSource

    return OpenCvCameraSource(entry.opencv, clock=clock, stale_after_s=entry.stale_after_s)

"""A hardware file made into the robot's driver: the motor board and one source per sensor role.

Entries that name the same source (the same kind and address, as SensorServer for both GPS and
heading) share one client, so each app or receiver is connected to once.
"""

from __future__ import annotations

import dataclasses

from pydantic import BaseModel

from bt_nav.clock import Clock
from bt_nav.drivers.hardware_file import (
    BridgeStream,
    GpsdStream,
    HardwareFile,
    NmeaStream,
    OpenCvCamera,
    SensorServerCompass,
    SensorServerStream,
)
from bt_nav.drivers.ioio import IoioBoard
from bt_nav.drivers.ioio_config import IoioConfig
from bt_nav.drivers.robot import IoioSonars, RobotDriver, SensorRoles
from bt_nav.drivers.sources import SensorSource

Address = tuple[str, str]
"""A source as (kind, address): entries with the same one share a client."""


def robot_driver(hardware: HardwareFile, clock: Clock) -> RobotDriver:
    """The robot of a hardware file, on the control loop's clock (nothing is opened until `setup()`)."""
    heading = hardware.heading
    offset_deg = 0.0 if isinstance(heading, BridgeStream) else heading.offset_deg
    board = IoioBoard(ioio_config(hardware), clock=clock)
    roles = sensor_roles(hardware, clock)
    if hardware.sonar == "ioio":
        roles = dataclasses.replace(roles, sonar=IoioSonars(board))
    return RobotDriver(board, roles, clock=clock, heading_offset_deg=offset_deg)


def ioio_config(hardware: HardwareFile) -> IoioConfig:
    """The IOIO board's settings: the motors entry's URL, pins and pulses."""
    motors = hardware.motors
    return IoioConfig(url=motors.ioio, **motors.model_dump(exclude={"ioio"}))


def address(entry: BaseModel) -> Address:
    """The kind of source an entry names (its first field) and that field's address."""
    kind = next(iter(type(entry).model_fields))
    return kind, str(getattr(entry, kind))


def sensor_roles(hardware: HardwareFile, clock: Clock) -> SensorRoles:
    """One source per distinct address, each given the roles the file names it for."""
    entries = {"gps": hardware.gps, "heading": hardware.heading, "camera": hardware.camera}
    groups: dict[Address, dict[str, BaseModel]] = {}
    for role, entry in entries.items():
        if entry is not None:
            groups.setdefault(address(entry), {})[role] = entry
    made = {where: _source(roles, clock) for where, roles in groups.items()}

    def source(role: str) -> SensorSource | None:
        entry = entries[role]
        return None if entry is None else made[address(entry)]

    return SensorRoles(gps=source("gps"), heading=source("heading"), camera=source("camera"))


def _source(roles: dict[str, BaseModel], clock: Clock) -> SensorSource:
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

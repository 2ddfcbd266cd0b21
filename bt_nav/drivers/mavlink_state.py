"""An ArduPilot vehicle's MAVLink messages as bt_nav readings, every field range-checked; no I/O.

`VehicleState` locks onto the first autopilot whose HEARTBEAT it sees and ignores every other sender.
It keeps the latest value of each field the driver uses, range-checked as it arrives: a field out of
its documented range (latitude 200°, a NaN yaw, a heading of 400°) counts as absent, never as a
reading. Readings are answered at a clock time:

- GPS: the position of GLOBAL_POSITION_INT (none at exactly 0, 0: ArduPilot's "no position yet"),
  stamped with its arrival; fresh while the latest GPS_RAW_INT, no older than `stale_after_s`, has a
  3D fix or better. Accuracy is GPS_RAW_INT's `h_acc` when given (a MAVLink 2 extension; 0 means not
  given), else HDOP (`eph` / 100) times the UERE of the fix type (the typical figures
  `bt_nav.drivers.nmea` uses), else `DEFAULT_HDOP` times that UERE.
- Heading, clockwise from true north (ArduPilot applies the declination itself): the first of
  GLOBAL_POSITION_INT `hdg` (UINT16_MAX: unknown), VFR_HUD `heading`, ATTITUDE `yaw` heard within
  `stale_after_s`.
- Sonar: DISTANCE_SENSOR by orientation: forward (ROTATION_NONE) is the centre sonar, YAW_315 the left,
  YAW_45 the right; centimetres to metres; a reading at or beyond its sensor's `max_distance` is no echo
  (inf), one at or below its `min_distance` is that minimum (too near to measure is not clear), and a
  sensor whose span is not 0 <= min < max is ignored. A rangefinder not heard within `stale_after_s` is
  missing: then there is no sonar reading, unless missing rangefinders read as clear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from bt_nav import geo
from bt_nav.blackboard.sensors import GpsFix, SonarRanges
from bt_nav.drivers.mavlink_decoder import enum_name
from bt_nav.drivers.sources import CompassReading

UINT16_MAX = 65535
UERE_BY_FIX_M: dict[int, float] = {
    mavlink.GPS_FIX_TYPE_3D_FIX: 5.0,
    mavlink.GPS_FIX_TYPE_DGPS: 2.0,
    mavlink.GPS_FIX_TYPE_RTK_FLOAT: 0.3,
    mavlink.GPS_FIX_TYPE_RTK_FIXED: 0.02,
    mavlink.GPS_FIX_TYPE_PPP: 2.0,
}
"""1-sigma user equivalent range error by GPS_FIX_TYPE, metres (others, and no fix: 5.0 m)."""
DEFAULT_UERE_M = 5.0
DEFAULT_HDOP = 2.0
"""HDOP assumed when GPS_RAW_INT gives neither `h_acc` nor `eph`."""
MAX_ACCURACY_M = 10_000.0
"""An `h_acc` beyond this (10 km) is not an accuracy but a fault; it counts as absent."""
ROVER_VEHICLE_TYPES = frozenset({mavlink.MAV_TYPE_GROUND_ROVER, mavlink.MAV_TYPE_SURFACE_BOAT})
"""The HEARTBEAT types of ArduPilot Rover (a boat is a Rover frame): whose mode numbers bt_nav uses."""
SONAR_ORIENTATIONS = (
    mavlink.MAV_SENSOR_ROTATION_YAW_315,  # forward-left: left sonar
    mavlink.MAV_SENSOR_ROTATION_NONE,  # forward: centre sonar
    mavlink.MAV_SENSOR_ROTATION_YAW_45,  # forward-right: right sonar
)
_HEADING_SOURCES = ("GLOBAL_POSITION_INT", "VFR_HUD", "ATTITUDE")


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """A vehicle HEARTBEAT.

    Args:
        time_s: Clock time it arrived.
        vehicle_type: MAV_TYPE.
        autopilot: MAV_AUTOPILOT.
        armed: Whether MAV_MODE_FLAG_SAFETY_ARMED is set.
        custom_mode: The autopilot's mode number (ArduPilot Rover's: MANUAL 0, HOLD 4, GUIDED 15, ...).
    """

    time_s: float
    vehicle_type: int
    autopilot: int
    armed: bool
    custom_mode: int


@dataclass(frozen=True, slots=True)
class CommandAck:
    """A COMMAND_ACK: which command, its MAV_RESULT, and whom it answers (0: unknown)."""

    command: int
    result: int
    target_system: int
    target_component: int


@dataclass(frozen=True, slots=True)
class StatusText:
    """A STATUSTEXT: its MAV_SEVERITY and its text, printable characters only."""

    severity: int
    text: str


@dataclass(frozen=True, slots=True)
class FirmwareVersion:
    """AUTOPILOT_VERSION's flight software version as `major.minor.patch-type` (`4.5.7-official`)."""

    version: str


Event = Heartbeat | CommandAck | StatusText | FirmwareVersion
"""What the driver acts on, from `VehicleState.update`."""


def _integer(message: Any, name: str) -> int | None:
    value = getattr(message, name, None)
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _finite(message: Any, name: str) -> float | None:
    value = getattr(message, name, None)
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return None


@dataclass(frozen=True, slots=True)
class _Timed:
    value: float
    time_s: float


@dataclass(frozen=True, slots=True)
class _GpsStatus:
    fix_type: int
    accuracy_m: float
    time_s: float


class VehicleState:
    """The latest range-checked readings of one vehicle, and whether its link is up.

    Args:
        heartbeat_timeout_s: The link is down once the latest HEARTBEAT is older than this.
        stale_after_s: A heading, rangefinder or GPS status older than this is dropped.
        missing_rangefinders_clear: A missing rangefinder reads as no echo (else: no sonar reading).
    """

    def __init__(
        self, heartbeat_timeout_s: float, stale_after_s: float, missing_rangefinders_clear: bool
    ) -> None:
        self._heartbeat_timeout_s = heartbeat_timeout_s
        self._stale_after_s = stale_after_s
        self._missing_clear = missing_rangefinders_clear
        self.target: tuple[int, int] | None = None
        """The (system, component) ids of the autopilot locked onto."""
        self.heartbeat: Heartbeat | None = None
        self._position: tuple[float, float, float] | None = None  # lat, lon, time
        self._gps: _GpsStatus | None = None
        self._headings: dict[str, _Timed] = {}
        self._ranges: dict[int, _Timed] = {}
        self._rc_inputs: tuple[int, ...] = ()

    def link_up(self, now_s: float) -> bool:
        """True while the latest vehicle HEARTBEAT is no older than the timeout."""
        beat = self.heartbeat
        return beat is not None and now_s - beat.time_s <= self._heartbeat_timeout_s

    def update(self, message: Any, time_s: float) -> Event | None:
        """Take one message that arrived at `time_s`; what the driver acts on, if it is such a message."""
        source = (message.get_srcSystem(), message.get_srcComponent())
        kind = message.get_type()
        if self.target is None:
            if kind != "HEARTBEAT" or not _is_autopilot(message):
                return None
            self.target = source
        if source != self.target:
            return None
        handler = _HANDLERS.get(kind)
        return handler(self, message, time_s) if handler is not None else None

    def gps(self) -> GpsFix | None:
        """The latest position with its accuracy; `fresh=False` without a current 3D fix."""
        position, status = self._position, self._gps
        if position is None or status is None:
            return None
        lat_deg, lon_deg, time_s = position
        current = time_s - status.time_s <= self._stale_after_s
        fresh = current and status.fix_type >= mavlink.GPS_FIX_TYPE_3D_FIX
        return GpsFix(lat_deg, lon_deg, status.accuracy_m, time_s, fresh=fresh)

    def heading(self, now_s: float) -> CompassReading | None:
        """The preferred current heading (true north), or None."""
        for source in _HEADING_SOURCES:
            reading = self._headings.get(source)
            if reading is not None and now_s - reading.time_s <= self._stale_after_s:
                return CompassReading(reading.value, "true", reading.time_s)
        return None

    def sonar(self, now_s: float) -> SonarRanges | None:
        """Left, centre and right ranges in metres; None while one is missing (unless missing is clear)."""
        ranges: list[float] = []
        times: list[float] = []
        for orientation in SONAR_ORIENTATIONS:
            reading = self._ranges.get(orientation)
            if reading is not None and now_s - reading.time_s <= self._stale_after_s:
                ranges.append(reading.value)
                times.append(reading.time_s)
            elif self._missing_clear:
                ranges.append(math.inf)
            else:
                return None
        return SonarRanges(ranges[0], ranges[1], ranges[2], min(times, default=now_s))

    def rc_input_us(self, channel: int) -> int | None:
        """RC_CHANNELS' latest value of a channel (1-based), in µs: an override shows here; None if unused."""
        if not 1 <= channel <= len(self._rc_inputs):
            return None
        value = self._rc_inputs[channel - 1]
        return value if 0 < value < UINT16_MAX else None

    def _on_heartbeat(self, message: Any, time_s: float) -> Event | None:
        base_mode, custom_mode = _integer(message, "base_mode"), _integer(message, "custom_mode")
        vehicle_type, autopilot = _integer(message, "type"), _integer(message, "autopilot")
        if base_mode is None or custom_mode is None or vehicle_type is None or autopilot is None:
            return None
        armed = bool(base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        self.heartbeat = Heartbeat(time_s, vehicle_type, autopilot, armed, custom_mode)
        return self.heartbeat

    def _on_global_position(self, message: Any, time_s: float) -> Event | None:
        lat, lon = _integer(message, "lat"), _integer(message, "lon")
        position = _position_deg(lat, lon)
        self._position = (*position, time_s) if position is not None else None
        hdg = _integer(message, "hdg")
        self._set_heading(
            "GLOBAL_POSITION_INT", hdg / 100.0 if hdg is not None and 0 <= hdg < 36000 else None, time_s
        )
        return None

    def _on_gps_raw(self, message: Any, time_s: float) -> Event | None:
        fix_type = _integer(message, "fix_type")
        if fix_type is None:
            return None
        uere_m = UERE_BY_FIX_M.get(fix_type, DEFAULT_UERE_M)
        h_acc, eph = _integer(message, "h_acc"), _integer(message, "eph")
        if h_acc is not None and 0 < h_acc <= MAX_ACCURACY_M * 1000:
            accuracy_m = h_acc / 1000.0
        elif eph is not None and 0 < eph < UINT16_MAX:
            accuracy_m = uere_m * eph / 100.0
        else:
            accuracy_m = uere_m * DEFAULT_HDOP
        self._gps = _GpsStatus(fix_type, accuracy_m, time_s)
        return None

    def _on_vfr_hud(self, message: Any, time_s: float) -> Event | None:
        heading = _integer(message, "heading")
        self._set_heading(
            "VFR_HUD", float(heading) if heading is not None and 0 <= heading <= 360 else None, time_s
        )
        return None

    def _on_attitude(self, message: Any, time_s: float) -> Event | None:
        yaw = _finite(message, "yaw")
        self._set_heading(
            "ATTITUDE", math.degrees(yaw) if yaw is not None and abs(yaw) <= 2 * math.pi else None, time_s
        )
        return None

    def _set_heading(self, source: str, heading_deg: float | None, time_s: float) -> None:
        if heading_deg is None:
            self._headings.pop(source, None)
        else:
            self._headings[source] = _Timed(geo.wrap_360(heading_deg), time_s)

    def _on_distance_sensor(self, message: Any, time_s: float) -> Event | None:
        names = ("orientation", "min_distance", "max_distance", "current_distance")
        orientation, low, high, current = (_integer(message, name) for name in names)
        if orientation is None or low is None or high is None or current is None:
            return None
        if orientation not in SONAR_ORIENTATIONS:
            return None
        if 0 <= low < high:
            self._ranges[orientation] = _Timed(_range_m(current, low, high), time_s)
        else:  # a sensor with no valid span says nothing: its earlier reading is not vouched for either
            self._ranges.pop(orientation, None)
        return None

    def _on_rc_channels(self, message: Any, time_s: float) -> Event | None:
        values = [_integer(message, f"chan{number}_raw") for number in range(1, 19)]
        self._rc_inputs = tuple(value if value is not None else UINT16_MAX for value in values)
        return None

    def _on_command_ack(self, message: Any, time_s: float) -> Event | None:
        fields = [
            _integer(message, name) for name in ("command", "result", "target_system", "target_component")
        ]
        command, result, system, component = (value if value is not None else 0 for value in fields)
        return CommandAck(command, result, system, component)

    def _on_statustext(self, message: Any, time_s: float) -> Event | None:
        severity, text = _integer(message, "severity"), getattr(message, "text", "")
        if severity is None or not isinstance(text, str):
            return None
        return StatusText(severity, "".join(c for c in text if c.isprintable()).strip())

    def _on_autopilot_version(self, message: Any, time_s: float) -> Event | None:
        version = _integer(message, "flight_sw_version")
        if version is None:
            return None
        major, minor, patch, kind = (version >> shift & 0xFF for shift in (24, 16, 8, 0))
        label = enum_name("FIRMWARE_VERSION_TYPE", kind, "FIRMWARE_VERSION_TYPE_").lower()
        return FirmwareVersion(f"{major}.{minor}.{patch}-{label}")


def _position_deg(lat: int | None, lon: int | None) -> tuple[float, float] | None:
    """Latitude and longitude in degrees from degE7; None out of range, or at 0, 0 ("no position")."""
    if lat is None or lon is None or (lat, lon) == (0, 0):
        return None
    if abs(lat) > 900_000_000 or abs(lon) > 1_800_000_000:
        return None
    return lat / 1e7, lon / 1e7


def _is_autopilot(message: Any) -> bool:
    """Whether a HEARTBEAT comes from a flight controller (not a GCS, gimbal or companion computer)."""
    autopilot, vehicle_type = _integer(message, "autopilot"), _integer(message, "type")
    return autopilot not in (None, mavlink.MAV_AUTOPILOT_INVALID) and vehicle_type not in (
        None,
        mavlink.MAV_TYPE_GCS,
    )


_HANDLERS = {
    "HEARTBEAT": VehicleState._on_heartbeat,
    "GLOBAL_POSITION_INT": VehicleState._on_global_position,
    "GPS_RAW_INT": VehicleState._on_gps_raw,
    "VFR_HUD": VehicleState._on_vfr_hud,
    "ATTITUDE": VehicleState._on_attitude,
    "DISTANCE_SENSOR": VehicleState._on_distance_sensor,
    "RC_CHANNELS": VehicleState._on_rc_channels,
    "COMMAND_ACK": VehicleState._on_command_ack,
    "STATUSTEXT": VehicleState._on_statustext,
    "AUTOPILOT_VERSION": VehicleState._on_autopilot_version,
}


def _range_m(current_cm: int, min_cm: int, max_cm: int) -> float:
    """A DISTANCE_SENSOR reading in metres, at least 1 cm.

    At or beyond the sensor's reach it is no echo (inf); at or below its minimum, as close as the sensor
    can tell: an obstacle too near to measure must not read as clear.
    """
    if current_cm >= max_cm:
        return math.inf
    return max(current_cm, min_cm, 1) / 100.0

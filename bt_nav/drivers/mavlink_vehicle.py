"""An ArduPilot Rover over MAVLink as bt_nav's motor board, sensor source and sonar source.

The autopilot does the low-level driving; bt_nav's tree decides where to go. `open()` waits for the
vehicle's HEARTBEAT, checks it is an ArduPilot Rover (mode numbers are per vehicle: 0 is MANUAL only
on a Rover), asks for AUTOPILOT_VERSION, requests the rate of each message it reads
(MAV_CMD_SET_MESSAGE_INTERVAL), then sets MANUAL and arms (`mavlink_session`). `set_pulses` sends
RC_CHANNELS_OVERRIDE on the configured channels, the others "ignore" (the control loop repeats it
within ArduPilot's RC_OVERRIDE_TIME); `close()` hands the vehicle back (neutral, released, disarmed or
HOLD). Readings (`mavlink_state`) are None while the link is down; headings are from true north, as
ArduPilot applies the declination itself.

`guide_to` hands the driving to the autopilot (GUIDED mode and a position target), `manual` takes it
back; in GUIDED, `set_pulses` refuses and `neutral` switches to HOLD.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from bt_nav.blackboard.command import PULSE_NEUTRAL_US, clamp_pulse
from bt_nav.blackboard.sensors import CameraFrame, GpsFix, SonarRanges
from bt_nav.clock import Clock, WallClock
from bt_nav.drivers import mavlink_messages as out
from bt_nav.drivers.mavlink_config import MavlinkConfig
from bt_nav.drivers.mavlink_decoder import enum_name, mode_name
from bt_nav.drivers.mavlink_session import GUIDED, MANUAL, OK, RoverSession
from bt_nav.drivers.mavlink_state import ROVER_VEHICLE_TYPES
from bt_nav.drivers.sources import CompassReading
from bt_nav.errors import ConfigError, DriverError, LinkDown

__all__ = ["MavlinkVehicle", "VehicleInfo"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class VehicleInfo:
    """What `open()` (or `start()`) found at the address.

    Args:
        url: The address.
        system_id: The vehicle's MAVLink system id (SYSID_THISMAV).
        component_id: Its autopilot's component id.
        vehicle_type: MAV_TYPE name (`GROUND_ROVER`, `SURFACE_BOAT`).
        autopilot: MAV_AUTOPILOT name (`ARDUPILOTMEGA`).
        firmware: Flight software version from AUTOPILOT_VERSION (`4.5.7-official`), if it answered.
    """

    url: str
    system_id: int
    component_id: int
    vehicle_type: str
    autopilot: str
    firmware: str | None


class MavlinkVehicle:
    """An ArduPilot Rover as a `MotorBoard`, `SensorSource` and `SonarSource`.

    Args:
        config: Address, channels, timeouts and rates.
        clock: Time of readings and of the heartbeat timeout (default `WallClock`; it must run at wall
            speed, as the vehicle's HEARTBEATs do).
    """

    def __init__(self, config: MavlinkConfig, clock: Clock | None = None) -> None:
        self._config = config
        self.handed_back: str | None = None
        """What closing it came to: `disarmed`, `in HOLD`, or why not (None until it drove and closed)."""
        self._url = config.url
        self._clock: Clock = clock if clock is not None else WallClock()
        self._session = RoverSession(config, self._clock)
        self._client = self._session.client
        self._lock = self._session.lock
        self._connected = False
        self._info: VehicleInfo | None = None

    @property
    def config(self) -> MavlinkConfig:
        """The vehicle's address and settings."""
        return self._config

    @property
    def info(self) -> VehicleInfo | None:
        """The vehicle found by `open()` or `start()`."""
        return self._info

    @property
    def armed(self) -> bool:
        """Whether the latest HEARTBEAT says armed."""
        with self._lock:
            beat = self._client.state.heartbeat
            return beat is not None and beat.armed

    @property
    def mode(self) -> str | None:
        """The latest HEARTBEAT's mode (`MANUAL`, `HOLD`, `GUIDED`, ...)."""
        with self._lock:
            beat = self._client.state.heartbeat
            return mode_name(beat.custom_mode) if beat is not None else None

    @property
    def link_up(self) -> bool:
        """Whether a vehicle HEARTBEAT came within the timeout."""
        with self._lock:
            return self._client.state.link_up(self._clock.now())

    def status_texts(self) -> list[str]:
        """The vehicle's latest STATUSTEXT messages, oldest first."""
        with self._lock:
            return self._client.texts_since(-float("inf"))

    def rc_input_us(self, channel: int) -> int | None:
        """RC_CHANNELS' value of an input channel in µs (an override shows here); None while down."""
        with self._lock:
            state = self._client.state
            return state.rc_input_us(channel) if state.link_up(self._clock.now()) else None

    # --- MotorBoard -------------------------------------------------------------------------------

    def open(self) -> VehicleInfo:
        """Connect, set MANUAL and arm, with throttle and steering neutral (once; again: the same info).

        Raises:
            ArmingRefused: If the vehicle refused to arm (no override was sent).
            DriverTimeout: If the vehicle sent no HEARTBEAT, or no COMMAND_ACK, in time.
            DriverError: If the address cannot be opened, it is no ArduPilot Rover, it refused MANUAL,
                or this vehicle was closed.
        """
        if self._session.driving:
            assert self._info is not None
            return self._info
        try:
            if not self._connected:
                self._connect()
            self._session.set_up(first=True)
        except DriverError:
            self.close()
            raise
        self._session.start_keeper()
        assert self._info is not None
        return self._info

    def set_pulses(self, throttle_us: int, steering_us: int) -> None:
        """Override throttle and steering with RC pulses (clamped to [1000, 2000] µs).

        Raises:
            LinkDown: While no HEARTBEAT comes, or the vehicle is being set up again.
            DriverError: If the vehicle was taken over, is in GUIDED, or was never opened or is closed.
        """
        with self._lock:
            self._session.check_drivable()
            if self._session.guided:
                raise DriverError(f"{self._url}: in GUIDED (guide_to); call manual() before set_pulses")
        if not self._session.send_pulses(clamp_pulse(throttle_us), clamp_pulse(steering_us)):
            raise LinkDown(f"{self._url}: the link failed")

    def neutral(self, reason: str) -> None:
        """Throttle and steering to neutral now (in GUIDED: HOLD as well); never raises."""
        with self._lock:
            driving, guided = self._session.driving, self._session.guided
            if not driving or self._session.taken_over:
                return  # nothing of bt_nav's is standing; a vehicle taken over is someone else's
        log.info("%s: neutral (%s)", self._url, reason)
        if guided:
            self._session.hold_now()
        self._session.send_pulses(PULSE_NEUTRAL_US, PULSE_NEUTRAL_US)

    def close(self) -> None:
        """Neutral, release the channels, disarm or HOLD (`on_exit`), then the link (idempotent)."""
        with self._lock:
            if self._session.closed:
                return
            self._session.closed = True
            self._session.ready = False
            driving = self._session.driving
        self._session.stop_keeper()
        if driving:
            self.handed_back = self._session.hand_back()
        self._client.close()

    # --- SensorSource, SonarSource ---------------------------------------------------------------

    def start(self) -> None:
        """Connect and receive without taking control (a no-op once `open()` connected).

        Raises:
            DriverError: As `open()`, for the connection.
        """
        if self._connected:
            return
        try:
            self._connect()
        except DriverError:
            self.close()
            raise

    def latest_gps(self) -> GpsFix | None:
        """The vehicle's position, `fresh=False` without a current 3D fix; None while the link is down."""
        with self._lock:
            state = self._client.state
            return state.gps() if state.link_up(self._clock.now()) else None

    def latest_heading(self) -> CompassReading | None:
        """The vehicle's heading from true north; None while the link is down."""
        with self._lock:
            now, state = self._clock.now(), self._client.state
            return state.heading(now) if state.link_up(now) else None

    def latest_camera(self) -> CameraFrame | None:
        """No camera: an autopilot sends bt_nav none."""
        return None

    def latest_sonar(self) -> SonarRanges | None:
        """Forward-left, forward and forward-right rangefinders, metres; None while the link is down."""
        with self._lock:
            now, state = self._clock.now(), self._client.state
            return state.sonar(now) if state.link_up(now) else None

    # --- GUIDED -----------------------------------------------------------------------------------

    def guide_to(self, lat_deg: float, lon_deg: float) -> None:
        """Let the autopilot drive to a position: GUIDED mode, then SET_POSITION_TARGET_GLOBAL_INT.

        Raises:
            ConfigError: If the position is out of range.
            LinkDown: While the link is down.
            DriverError: As `set_pulses`, and if the vehicle refuses GUIDED.
        """
        if not (-90.0 <= lat_deg <= 90.0 and -180.0 <= lon_deg <= 180.0):  # also refuses NaN
            raise ConfigError(
                f"Expected latitude in [-90, 90], longitude in [-180, 180], actually: {lat_deg}, {lon_deg}"
            )
        with self._lock:
            self._session.check_drivable()
            beat = self._client.state.heartbeat
            in_guided = self._session.guided and beat is not None and beat.custom_mode == GUIDED
        if not in_guided:  # (again, after `neutral` stopped it in HOLD)
            self._session.change_mode(GUIDED)
        self._client.send(out.guided_target(self._client.target, lat_deg, lon_deg))

    def manual(self) -> None:
        """Back from `guide_to` to MANUAL with neutral pulses (a no-op in MANUAL).

        Raises:
            LinkDown: While the link is down.
            DriverError: As `set_pulses`, and if the vehicle refuses MANUAL.
        """
        with self._lock:
            self._session.check_drivable()
            guided = self._session.guided
        if guided:
            self._session.change_mode(MANUAL)
            self._session.send_pulses(PULSE_NEUTRAL_US, PULSE_NEUTRAL_US)

    # --- connection ---------------------------------------------------------------------------------

    def _connect(self) -> None:
        """Open the link, wait for the first HEARTBEAT, check the vehicle, ask its version and rates."""
        if self._session.closed:
            raise DriverError(f"{self._url}: closed")
        self._connected = True
        beat = self._client.connect()
        vehicle = enum_name("MAV_TYPE", beat.vehicle_type, "MAV_TYPE_")
        autopilot = enum_name("MAV_AUTOPILOT", beat.autopilot, "MAV_AUTOPILOT_")
        if (
            beat.autopilot != mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
            or beat.vehicle_type not in ROVER_VEHICLE_TYPES
        ):
            raise DriverError(
                f"{self._url}: the vehicle is a {vehicle} running {autopilot}, not an ArduPilot Rover"
            )
        self._request_version()
        self._session.request_rates()
        self._info = VehicleInfo(self._url, *self._client.target, vehicle, autopilot, self._client.firmware)
        log.info("%s: %s %s, firmware %s", self._url, autopilot, vehicle, self._info.firmware or "unknown")

    def _request_version(self) -> None:
        try:
            result = self._client.command(
                mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION
            )
        except DriverError:  # optional: the version only fills `info`
            return
        if result == OK:
            with self._lock:
                self._lock.wait_for(lambda: self._client.firmware is not None, self._config.command_timeout_s)

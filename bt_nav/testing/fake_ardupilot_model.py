"""What a fake ArduPilot Rover does with what it hears, and what it sends of itself; no sockets.

Written from the MAVLink common message set and ArduPilot Rover's documented behaviour, with pymavlink's
ardupilotmega dialect, as system 1, component 1 (MAV_COMP_ID_AUTOPILOT1):

- HEARTBEAT at 1 Hz (`heartbeat_hz`): GROUND_ROVER, ARDUPILOTMEGA, SAFETY_ARMED while armed, the
  Rover mode number.
- Telemetry (`fake_ardupilot_telemetry`) at the intervals MAV_CMD_SET_MESSAGE_INTERVAL sets (-1 off,
  0 the default), none until asked unless `default_rates_hz` says otherwise.
- COMMAND_LONG answered with a COMMAND_ACK addressed to its sender: COMPONENT_ARM_DISARM (a refusal is a
  "PreArm: ..." STATUSTEXT, then MAV_RESULT_FAILED), DO_SET_MODE, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE
  (AUTOPILOT_VERSION: 4.5.7-official); any other MAV_RESULT_UNSUPPORTED. SET_MODE is applied and
  acknowledged with its message id, as ArduPilot does.
- RC_CHANNELS_OVERRIDE only from system `sysid_mygcs` (SYSID_MYGCS): UINT16_MAX ignores a channel and 0
  releases it (channels 9-18: 0 or UINT16_MAX ignore, UINT16_MAX - 1 releases); an override lasts
  RC_OVERRIDE_TIME (3 s). Outputs follow the inputs only armed in MANUAL (without an RC radio an input
  with no override is neutral); in GUIDED the rover drives to the SET_POSITION_TARGET_GLOBAL_INT
  position; otherwise the outputs are neutral.
- GCS failsafe (FS_GCS_ENABLE; off unless `gcs_failsafe`): no HEARTBEAT from SYSID_MYGCS for FS_TIMEOUT
  (1.5 s) after one came: "GCS Failsafe", overrides cleared, then HOLD (FS_ACTION 2) or disarmed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any, ClassVar, Literal

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from bt_nav import geo
from bt_nav.testing.fake_ardupilot_body import BodyReading, KinematicBody, RoverBody
from bt_nav.testing.fake_ardupilot_telemetry import NEUTRAL_US, RANGEFINDERS, TELEMETRY, UINT16_MAX, Frame

SYSTEM_ID, COMPONENT_ID = 1, mavlink.MAV_COMP_ID_AUTOPILOT1
ROVER_MODES = frozenset({0, 1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 15})
"""Rover modes a GCS may set: MANUAL 0, ACRO 1, STEERING 3, HOLD 4, LOITER 5, ..., GUIDED 15."""
FIRMWARE = (4 << 24) | (5 << 16) | (7 << 8) | mavlink.FIRMWARE_VERSION_TYPE_OFFICIAL
"""AUTOPILOT_VERSION flight_sw_version: 4.5.7, official."""
GUIDED_THROTTLE_US, GUIDED_ARRIVED_M, GUIDED_GAIN_US_PER_DEG = 1700, 2.0, 10.0
GLOBAL_FRAMES = frozenset({
    mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
})  # fmt: skip
"""The frames ArduPilot Rover takes a SET_POSITION_TARGET_GLOBAL_INT in."""
POSITION_IGNORED = mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE
ACCELERATION_IGNORED = (
    mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
)
"""ArduPilot Rover drops a target whose type_mask does not ignore acceleration."""
_OK: int = mavlink.MAV_RESULT_ACCEPTED
_FAILED: int = mavlink.MAV_RESULT_FAILED
_DENIED: int = mavlink.MAV_RESULT_DENIED


_Handler = Callable[["RoverAutopilot", Any, tuple[int, int], float], list[Any]]
"""Acts on a message (autopilot, message, sender, time) and returns the replies."""
_Command = Callable[["RoverAutopilot", Any, float, list[Any]], int]
"""Runs a COMMAND_LONG (autopilot, message, time, replies to add to) and returns its MAV_RESULT."""


class RoverAutopilot:
    """The autopilot's state and rules, stepped and fed by a `FakeArduPilotRover` (under its lock).

    Args:
        body: What the servo outputs drive (default: a `KinematicBody` near Encinitas).
        refuse_arming: Refuse to arm with this PreArm reason ("Throttle below failsafe"); settable.
        rangefinders: Which of `RANGEFINDERS` are fitted; settable.
        fix_type: The GPS_FIX_TYPE reported once the body has a fix; settable.
        default_rates_hz: Telemetry streamed before any SET_MESSAGE_INTERVAL (name -> Hz).
        gcs_failsafe: FS_GCS_ENABLE with FS_ACTION: off, HOLD, or disarm.
        fs_timeout_s: FS_TIMEOUT: how long without a GCS HEARTBEAT sets the failsafe off.
        rc_override_time_s: RC_OVERRIDE_TIME.
        sysid_mygcs: SYSID_MYGCS: the only system whose overrides count.
        steering_channel: RCMAP_ROLL, the steering input channel.
        throttle_channel: RCMAP_THROTTLE.
        step_hz: Rate of the body's steps.
        heartbeat_hz: Rate of HEARTBEAT (ArduPilot's is 1 Hz; tests may hurry it).
    """

    def __init__(
        self,
        body: RoverBody | None = None,
        refuse_arming: str | None = None,
        rangefinders: Iterable[str] = tuple(RANGEFINDERS),
        fix_type: int = mavlink.GPS_FIX_TYPE_3D_FIX,
        default_rates_hz: Mapping[str, float] | None = None,
        gcs_failsafe: Literal["off", "hold", "disarm"] = "off",
        fs_timeout_s: float = 1.5,
        rc_override_time_s: float = 3.0,
        sysid_mygcs: int = 255,
        steering_channel: int = 1,
        throttle_channel: int = 3,
        step_hz: float = 50.0,
        heartbeat_hz: float = 1.0,
    ) -> None:
        self.body: RoverBody = body if body is not None else KinematicBody()
        self.refuse_arming = refuse_arming
        self.rangefinders = frozenset(rangefinders)
        self.fix_type = fix_type
        self._defaults = {name: 1.0 / rate_hz for name, rate_hz in (default_rates_hz or {}).items()}
        self._intervals = dict(self._defaults)
        self._next_send: dict[str, float] = {}
        self._gcs_failsafe, self._fs_timeout_s = gcs_failsafe, fs_timeout_s
        self._override_time_s = rc_override_time_s
        self._sysid_mygcs = sysid_mygcs
        self._steering_ch, self._throttle_ch = steering_channel, throttle_channel
        self._step_s = 1.0 / step_hz
        self._beat_s = 1.0 / heartbeat_hz
        self.armed = False
        self.mode = mavlink.ROVER_MODE_MANUAL
        self.outputs = (NEUTRAL_US, NEUTRAL_US)
        """The servo outputs (throttle, steering), µs."""
        self.guided_target: tuple[float, float] | None = None
        self.reading: BodyReading | None = None
        """What the body read at the latest step."""
        self._overrides: dict[int, tuple[int, float]] = {}  # channel -> (µs, time received)
        self._last_gcs_heartbeat: float | None = None
        self._failsafe = False
        self._boot_s: float | None = None
        self._next_step = self._next_beat = -math.inf

    def rc_input_us(self, channel: int) -> int:
        """A channel's input: its fresh override, else neutral (no RC radio)."""
        held = self._overrides.get(channel)
        return held[0] if held is not None else NEUTRAL_US

    def force_mode(self, mode: int) -> None:
        """Change mode as an RC mode switch would."""
        self._set_mode(mode)

    def force_disarm(self) -> None:
        """Disarm as an RC stick or the safety switch would."""
        self.armed = False

    def receive(self, message: Any, now: float) -> list[Any]:
        """Act on one message from a client; the replies to send."""
        handler = self._HANDLERS.get(message.get_type())
        sender = (message.get_srcSystem(), message.get_srcComponent())
        return handler(self, message, sender, now) if handler is not None else []

    def tick(self, now: float, talking: bool) -> list[Any]:
        """Expire overrides, run the failsafe, step the body; then (if `talking`) what is due to send."""
        if self._boot_s is None:
            self._boot_s = now
        for channel, (_, received_s) in list(self._overrides.items()):
            if now - received_s > self._override_time_s:
                del self._overrides[channel]
        sent = self._check_gcs_failsafe(now)
        if now >= self._next_step:
            self._next_step = now + self._step_s
            self.outputs = self._servo_outputs()
            self.reading = self.body.step(*self.outputs)
        if not talking:
            return []
        if now >= self._next_beat:
            self._next_beat = now + self._beat_s
            sent.append(self._heartbeat())
        for name, interval_s in self._intervals.items():
            if now >= self._next_send.get(name, -math.inf):
                self._next_send[name] = now + interval_s
                sent += self._telemetry(name, now)
        return sent

    # --- messages in ------------------------------------------------------------------------------

    def _on_heartbeat(self, message: Any, sender: tuple[int, int], now: float) -> list[Any]:
        if sender[0] != self._sysid_mygcs:
            return []
        self._last_gcs_heartbeat = now
        if not self._failsafe:
            return []
        self._failsafe = False
        return [_statustext(mavlink.MAV_SEVERITY_INFO, "GCS Failsafe Cleared")]

    def _on_command_long(self, message: Any, sender: tuple[int, int], now: float) -> list[Any]:
        if message.target_system not in (0, SYSTEM_ID) or message.target_component not in (0, COMPONENT_ID):
            return []
        replies: list[Any] = []
        handler = self._COMMANDS.get(message.command)
        result = (
            handler(self, message, now, replies) if handler is not None else mavlink.MAV_RESULT_UNSUPPORTED
        )
        return [*replies, mavlink.MAVLink_command_ack_message(message.command, result, 0, 0, *sender)]

    def _arm_disarm(self, message: Any, now: float, replies: list[Any]) -> int:
        if message.param1 == 0.0:
            self.armed = False
            return _OK
        if message.param1 != 1.0:
            return _DENIED
        if not self.armed and self.refuse_arming is not None:
            replies.append(_statustext(mavlink.MAV_SEVERITY_CRITICAL, f"PreArm: {self.refuse_arming}"))
            return _FAILED
        self.armed = True
        return _OK

    def _do_set_mode(self, message: Any, now: float, replies: list[Any]) -> int:
        custom = int(message.param1) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if not custom or message.param2 not in ROVER_MODES:
            return _FAILED
        self._set_mode(int(message.param2))
        return _OK

    def _set_message_interval(self, message: Any, now: float, replies: list[Any]) -> int:
        name = _telemetry_name(message.param1)
        if name is None:
            return _DENIED
        self._intervals.pop(name, None)
        if message.param2 == 0 and name in self._defaults:
            self._intervals[name] = self._defaults[name]
        elif message.param2 > 0:
            self._intervals[name] = message.param2 / 1e6
        self._next_send[name] = now
        return _OK

    def _request_message(self, message: Any, now: float, replies: list[Any]) -> int:
        if message.param1 == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            replies.append(_autopilot_version())
            return _OK
        name = _telemetry_name(message.param1)
        if name is None:
            return _DENIED
        replies += self._telemetry(name, now)
        return _OK

    def _on_set_mode(self, message: Any, sender: tuple[int, int], now: float) -> list[Any]:
        if message.target_system != SYSTEM_ID:
            return []
        custom = message.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        ok = bool(custom) and message.custom_mode in ROVER_MODES
        if ok:
            self._set_mode(message.custom_mode)
        result = _OK if ok else _FAILED
        return [mavlink.MAVLink_command_ack_message(mavlink.MAVLINK_MSG_ID_SET_MODE, result, 0, 0, *sender)]

    def _on_rc_override(self, message: Any, sender: tuple[int, int], now: float) -> list[Any]:
        if sender[0] != self._sysid_mygcs or message.target_system not in (0, SYSTEM_ID):
            return []  # as ArduPilot: overrides from anyone but its GCS are dropped without a word
        for channel in range(1, 19):
            value = getattr(message, f"chan{channel}_raw")
            extension = channel > 8
            if value == (UINT16_MAX - 1 if extension else 0):
                self._overrides.pop(channel, None)
            elif value != UINT16_MAX and not (extension and value == 0):
                self._overrides[channel] = (value, now)
        return []

    def _on_guided_target(self, message: Any, sender: tuple[int, int], now: float) -> list[Any]:
        if self.mode != mavlink.ROVER_MODE_GUIDED or message.coordinate_frame not in GLOBAL_FRAMES:
            return []
        if message.type_mask & POSITION_IGNORED:
            return []  # a velocity or heading target, which this fake does not follow
        if message.type_mask & ACCELERATION_IGNORED != ACCELERATION_IGNORED:
            return [
                _statustext(
                    mavlink.MAV_SEVERITY_INFO, "Ignoring SET_POSITION_TARGET_GLOBAL_INT; set ACC_IGNORE"
                )
            ]
        lat_deg, lon_deg = message.lat_int / 1e7, message.lon_int / 1e7
        if abs(lat_deg) <= 90 and abs(lon_deg) <= 180:
            self.guided_target = (lat_deg, lon_deg)
        return []

    # --- the vehicle ------------------------------------------------------------------------------

    def _set_mode(self, mode: int) -> None:
        if mode != self.mode:
            self.guided_target = None
        self.mode = mode

    def _check_gcs_failsafe(self, now: float) -> list[Any]:
        last = self._last_gcs_heartbeat
        if self._gcs_failsafe == "off" or last is None or self._failsafe or now - last <= self._fs_timeout_s:
            return []
        if self.mode == mavlink.ROVER_MODE_HOLD:
            return []  # Rover's failsafe does not act in HOLD
        self._failsafe = True
        self._overrides.clear()
        if self._gcs_failsafe == "hold":
            self._set_mode(mavlink.ROVER_MODE_HOLD)
        else:
            self.armed = False
        return [_statustext(mavlink.MAV_SEVERITY_WARNING, "GCS Failsafe")]

    def _servo_outputs(self) -> tuple[int, int]:
        if not self.armed:
            return NEUTRAL_US, NEUTRAL_US
        if self.mode == mavlink.ROVER_MODE_MANUAL:
            return self.rc_input_us(self._throttle_ch), self.rc_input_us(self._steering_ch)
        reading, target = self.reading, self.guided_target
        if self.mode != mavlink.ROVER_MODE_GUIDED or target is None or reading is None:
            return NEUTRAL_US, NEUTRAL_US
        if reading.lat_deg is None or reading.lon_deg is None:
            return NEUTRAL_US, NEUTRAL_US
        distance_m, bearing_deg = geo.distance_and_bearing(reading.lat_deg, reading.lon_deg, *target)
        if distance_m < GUIDED_ARRIVED_M:
            return NEUTRAL_US, NEUTRAL_US
        turn_us = GUIDED_GAIN_US_PER_DEG * geo.wrap_180(bearing_deg - reading.heading_deg)
        return GUIDED_THROTTLE_US, round(NEUTRAL_US + max(-500.0, min(500.0, turn_us)))

    # --- messages out -----------------------------------------------------------------------------

    def _heartbeat(self) -> Any:
        base_mode = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.mode == mavlink.ROVER_MODE_MANUAL:
            base_mode |= mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if self.armed:
            base_mode |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        status = mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GROUND_ROVER,
            mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode,
            self.mode,
            status,
            3,
        )

    def _telemetry(self, name: str, now: float) -> list[Any]:
        if self.reading is None or self._boot_s is None:
            return []
        inputs = [self.rc_input_us(channel) if channel <= 8 else 0 for channel in range(1, 19)]
        boot_ms = int((now - self._boot_s) * 1000) & 0xFFFFFFFF
        frame = Frame(boot_ms, self.fix_type, self.outputs, inputs, self.rangefinders)
        return TELEMETRY[name](self.reading, frame)

    _HANDLERS: ClassVar[dict[str, _Handler]] = {
        "HEARTBEAT": _on_heartbeat,
        "COMMAND_LONG": _on_command_long,
        "SET_MODE": _on_set_mode,
        "RC_CHANNELS_OVERRIDE": _on_rc_override,
        "SET_POSITION_TARGET_GLOBAL_INT": _on_guided_target,
    }
    _COMMANDS: ClassVar[dict[int, _Command]] = {
        mavlink.MAV_CMD_COMPONENT_ARM_DISARM: _arm_disarm,
        mavlink.MAV_CMD_DO_SET_MODE: _do_set_mode,
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
        mavlink.MAV_CMD_REQUEST_MESSAGE: _request_message,
    }


def _telemetry_name(message_id: float) -> str | None:
    return next(
        (name for name in TELEMETRY if getattr(mavlink, f"MAVLINK_MSG_ID_{name}") == message_id), None
    )


def _statustext(severity: int, text: str) -> Any:
    return mavlink.MAVLink_statustext_message(severity, text.encode("ascii")[:50])


def _autopilot_version() -> Any:
    capabilities = (
        mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    )
    return mavlink.MAVLink_autopilot_version_message(
        capabilities, FIRMWARE, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0
    )

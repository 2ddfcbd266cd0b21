"""The MAVLink messages bt_nav sends an ArduPilot vehicle, built with pymavlink's ardupilotmega dialect.

RC_CHANNELS_OVERRIDE per the common message set: on channels 1-8, UINT16_MAX means "ignore this field"
and 0 "release it to the RC radio"; on channels 9-18 (a MAVLink 2 extension) 0 and UINT16_MAX mean
ignore and UINT16_MAX - 1 release. ArduPilot takes overrides only from the system id in SYSID_MYGCS and
drops each one RC_OVERRIDE_TIME (default 3 s) after it arrived, so the control loop repeats them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from bt_nav.drivers.mavlink_state import UINT16_MAX

RC_CHANNELS = 18
"""Channels an RC_CHANNELS_OVERRIDE carries."""
_FIRST_EXTENSION_CHANNEL = 9
GUIDED_POSITION_MASK = (
    mavlink.POSITION_TARGET_TYPEMASK_Z_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_VY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_VZ_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)
"""SET_POSITION_TARGET type_mask "use latitude and longitude only" (3580, as ArduPilot Rover documents)."""


def _ignore(channel: int) -> int:
    return UINT16_MAX if channel < _FIRST_EXTENSION_CHANNEL else 0


def _release(channel: int) -> int:
    return 0 if channel < _FIRST_EXTENSION_CHANNEL else UINT16_MAX - 1


def rc_override(target: tuple[int, int], pulses_us: Mapping[int, int]) -> Any:
    """Override the given channels (1-based) with pulses in µs; every other channel is left alone."""
    values = [pulses_us.get(channel, _ignore(channel)) for channel in range(1, RC_CHANNELS + 1)]
    return mavlink.MAVLink_rc_channels_override_message(*target, *values)


def rc_release(target: tuple[int, int], channels: Sequence[int]) -> Any:
    """Hand the given channels back to the RC radio; every other channel is left alone."""
    values = [_release(ch) if ch in channels else _ignore(ch) for ch in range(1, RC_CHANNELS + 1)]
    return mavlink.MAVLink_rc_channels_override_message(*target, *values)


def command_long(target: tuple[int, int], command: int, confirmation: int, *params: float) -> Any:
    """A COMMAND_LONG with up to seven parameters (missing ones 0); `confirmation` counts resends."""
    padded = [float(value) for value in params] + [0.0] * (7 - len(params))
    return mavlink.MAVLink_command_long_message(*target, command, confirmation, *padded)


def set_mode(target_system: int, custom_mode: int) -> Any:
    """SET_MODE to an autopilot's own mode number (superseded by MAV_CMD_DO_SET_MODE; still honoured)."""
    return mavlink.MAVLink_set_mode_message(
        target_system, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode
    )


def gcs_heartbeat() -> Any:
    """bt_nav's HEARTBEAT: a ground station (ArduPilot's GCS failsafe counts these from SYSID_MYGCS)."""
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
    )


def guided_target(target: tuple[int, int], lat_deg: float, lon_deg: float) -> Any:
    """SET_POSITION_TARGET_GLOBAL_INT: drive to a latitude and longitude (GUIDED mode only)."""
    return mavlink.MAVLink_set_position_target_global_int_message(
        0, *target, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, GUIDED_POSITION_MASK,
        round(lat_deg * 1e7), round(lon_deg * 1e7), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    )  # fmt: skip

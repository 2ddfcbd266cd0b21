"""The telemetry messages a fake ArduPilot Rover sends about its body, built per the MAVLink common set.

Units as the spec gives them: positions in degE7, velocities in cm/s, headings in cdeg (GLOBAL_POSITION_INT,
GPS_RAW_INT `cog`) or whole degrees (VFR_HUD), yaw in radians in [-pi, pi] (ATTITUDE), ranges in cm
(DISTANCE_SENSOR), pulses in µs. SERVO_OUTPUT_RAW carries steering on SERVO1 and throttle on SERVO3,
ArduPilot Rover's default output functions (GroundSteering 26, Throttle 70).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from bt_nav import geo
from bt_nav.testing.fake_ardupilot_body import BodyReading

UINT16_MAX = 65535
NEUTRAL_US = 1500
RANGE_MIN_CM, RANGE_MAX_CM = 20, 700
"""The rangefinders' limits (a MaxBotix-class sonar): nothing in range reads as the maximum."""
ALTITUDE_MM = 20_000
GPS_UERE_M = 5.0
"""Accuracy = HDOP times this: the HDOP (`eph`) reported for an accuracy."""
RANGEFINDERS = {
    "forward_left": mavlink.MAV_SENSOR_ROTATION_YAW_315,
    "forward": mavlink.MAV_SENSOR_ROTATION_NONE,
    "forward_right": mavlink.MAV_SENSOR_ROTATION_YAW_45,
}
"""The rangefinders by name with their orientation (RNGFNDn_ORIENT), in the order of the body's ranges."""


@dataclass(frozen=True, slots=True)
class Frame:
    """What the telemetry describes beyond the body: the autopilot's side of one instant.

    Args:
        boot_ms: Milliseconds since the autopilot booted.
        fix_type: The GPS_FIX_TYPE once there is a fix.
        outputs: Servo outputs (throttle, steering), µs.
        inputs: RC inputs of channels 1-18, µs (0: none).
        rangefinders: The names of the rangefinders fitted.
    """

    boot_ms: int
    fix_type: int
    outputs: tuple[int, int]
    inputs: Sequence[int]
    rangefinders: Collection[str]


def _deg_e7(value_deg: float | None) -> int:
    return 0 if value_deg is None else round(value_deg * 1e7)


def _cm_s(value_mps: float) -> int:
    return max(-32768, min(32767, round(value_mps * 100)))


def global_position_int(r: BodyReading, f: Frame) -> list[Any]:
    """The position (0, 0 before a fix), velocity north/east and heading."""
    heading = math.radians(r.heading_deg)
    north, east = _cm_s(r.speed_mps * math.cos(heading)), _cm_s(r.speed_mps * math.sin(heading))
    lat, lon, hdg = _deg_e7(r.lat_deg), _deg_e7(r.lon_deg), round(r.heading_deg * 100) % 36000
    return [
        mavlink.MAVLink_global_position_int_message(f.boot_ms, lat, lon, ALTITUDE_MM, 0, north, east, 0, hdg)
    ]


def gps_raw_int(r: BodyReading, f: Frame) -> list[Any]:
    """The fix type (no fix before the first), position, HDOP, speed, course and `h_acc`."""
    fix = f.fix_type if r.lat_deg is not None else mavlink.GPS_FIX_TYPE_NO_FIX
    hdop = max(1, min(UINT16_MAX - 1, round(r.accuracy_m / GPS_UERE_M * 100)))
    speed, course = min(UINT16_MAX - 1, round(r.speed_mps * 100)), round(r.heading_deg * 100) % 36000
    h_acc = round(r.accuracy_m * 1000)
    return [
        mavlink.MAVLink_gps_raw_int_message(
            f.boot_ms * 1000, fix, _deg_e7(r.lat_deg), _deg_e7(r.lon_deg), ALTITUDE_MM, hdop, UINT16_MAX,
            speed, course, 12, ALTITUDE_MM, h_acc, 2 * h_acc, 100, 0, 0,
        )
    ]  # fmt: skip


def vfr_hud(r: BodyReading, f: Frame) -> list[Any]:
    """Speed, whole-degree heading and throttle percent."""
    throttle_pct = max(0, min(100, round((f.outputs[0] - NEUTRAL_US) / 5)))
    heading = round(r.heading_deg) % 360
    return [mavlink.MAVLink_vfr_hud_message(r.speed_mps, r.speed_mps, heading, throttle_pct, 20.0, 0.0)]


def attitude(r: BodyReading, f: Frame) -> list[Any]:
    """Level, with the heading as yaw in [-pi, pi] and the turn rate as yaw speed."""
    yaw, yaw_rate = math.radians(geo.wrap_180(r.heading_deg)), math.radians(r.yaw_rate_dps)
    return [mavlink.MAVLink_attitude_message(f.boot_ms, 0.0, 0.0, yaw, 0.0, 0.0, yaw_rate)]


def distance_sensor(r: BodyReading, f: Frame) -> list[Any]:
    """One DISTANCE_SENSOR per fitted rangefinder."""
    messages = []
    for index, (name, orientation) in enumerate(RANGEFINDERS.items()):
        if name in f.rangefinders:
            range_m = r.ranges_m[index]
            current = RANGE_MAX_CM if math.isinf(range_m) else max(0, min(RANGE_MAX_CM, round(range_m * 100)))
            kind = mavlink.MAV_DISTANCE_SENSOR_ULTRASOUND
            messages.append(
                mavlink.MAVLink_distance_sensor_message(
                    f.boot_ms, RANGE_MIN_CM, RANGE_MAX_CM, current, kind, index, orientation, 0
                )
            )
    return messages


def servo_output_raw(r: BodyReading, f: Frame) -> list[Any]:
    """Steering on SERVO1, throttle on SERVO3."""
    throttle, steering = f.outputs
    return [
        mavlink.MAVLink_servo_output_raw_message(f.boot_ms * 1000, 0, steering, 0, throttle, 0, 0, 0, 0, 0)
    ]


def rc_channels(r: BodyReading, f: Frame) -> list[Any]:
    """The RC inputs (overrides show here, as in ArduPilot); 8 channels, RSSI unknown."""
    return [mavlink.MAVLink_rc_channels_message(f.boot_ms, 8, *f.inputs, 255)]


TELEMETRY: dict[str, Callable[[BodyReading, Frame], list[Any]]] = {
    "GLOBAL_POSITION_INT": global_position_int,
    "GPS_RAW_INT": gps_raw_int,
    "VFR_HUD": vfr_hud,
    "ATTITUDE": attitude,
    "DISTANCE_SENSOR": distance_sensor,
    "SERVO_OUTPUT_RAW": servo_output_raw,
    "RC_CHANNELS": rc_channels,
}
"""Each message the fake streams, by name, and how it is made."""

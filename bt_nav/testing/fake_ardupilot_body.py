"""What moves a `FakeArduPilotRover`: its servo outputs in, position, heading and ranges out.

`KinematicBody` is a unicycle on WGS84 (throttle sets speed, steering the turn rate) with settable
rangefinder ranges, for tests. `SimulatorBody` is bt_nav's simulator: the servo outputs drive a
`SimDriver`, and its GPS fix, compass (true heading: magnetic plus declination, as ArduPilot reports)
and sonars become what the fake autopilot sends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from bt_nav import geo
from bt_nav.blackboard.command import PULSE_NEUTRAL_US, MotorCommand
from bt_nav.clock import Clock, WallClock
from bt_nav.drivers.sim import SimDriver

_HALF_RANGE_US = 500.0
NO_RANGES = (math.inf, math.inf, math.inf)


@dataclass(frozen=True, slots=True)
class BodyReading:
    """Where the rover is and what its sensors see, as an autopilot would know it.

    Args:
        lat_deg: Latitude of the latest GPS fix, or None before the first.
        lon_deg: Longitude of the latest GPS fix, or None before the first.
        accuracy_m: The fix's horizontal accuracy (1 sigma), metres.
        heading_deg: Heading clockwise from true north.
        speed_mps: Ground speed.
        yaw_rate_dps: Turn rate, clockwise positive, degrees per second.
        ranges_m: Forward-left, forward and forward-right ranges in metres (inf: nothing in range).
    """

    lat_deg: float | None
    lon_deg: float | None
    accuracy_m: float
    heading_deg: float
    speed_mps: float
    yaw_rate_dps: float
    ranges_m: tuple[float, float, float] = NO_RANGES


class RoverBody(Protocol):
    """Anything the fake autopilot's servo outputs can drive."""

    def step(self, throttle_us: int, steering_us: int) -> BodyReading:
        """Move to now under these outputs (held since the last step) and read the sensors."""
        ...


class KinematicBody:
    """A unicycle: speed and turn rate proportional to the throttle and steering pulses.

    Args:
        lat_deg: Start latitude.
        lon_deg: Start longitude.
        heading_deg: Start heading from true north.
        max_speed_mps: Speed at full throttle (2000 µs); reverse below 1500 µs.
        max_turn_dps: Turn rate at full steering (2000 µs turns right).
        accuracy_m: The GPS accuracy reported.
        clock: Time of steps (default `WallClock`).
    """

    def __init__(
        self,
        lat_deg: float = 33.0340,
        lon_deg: float = -117.2815,
        heading_deg: float = 0.0,
        max_speed_mps: float = 2.0,
        max_turn_dps: float = 90.0,
        accuracy_m: float = 1.5,
        clock: Clock | None = None,
    ) -> None:
        self._clock: Clock = clock if clock is not None else WallClock()
        self._lat, self._lon, self._heading = lat_deg, lon_deg, heading_deg
        self._max_speed, self._max_turn = max_speed_mps, max_turn_dps
        self._accuracy_m = accuracy_m
        self._last_s = self._clock.now()
        self.ranges_m: tuple[float, float, float] = NO_RANGES
        """What the three rangefinders see; set it to put an obstacle in front."""

    def step(self, throttle_us: int, steering_us: int) -> BodyReading:
        """Integrate the pulses since the last step."""
        now = self._clock.now()
        dt, self._last_s = now - self._last_s, now
        speed = self._max_speed * (throttle_us - PULSE_NEUTRAL_US) / _HALF_RANGE_US
        turn = self._max_turn * (steering_us - PULSE_NEUTRAL_US) / _HALF_RANGE_US
        self._heading = geo.wrap_360(self._heading + turn * dt)
        if speed != 0.0 and dt > 0.0:
            self._lat, self._lon = geo.destination(self._lat, self._lon, self._heading, speed * dt)
        return BodyReading(
            self._lat, self._lon, self._accuracy_m, self._heading, abs(speed), turn, self.ranges_m
        )


class SimulatorBody:
    """bt_nav's simulated robot as the fake autopilot's body.

    Args:
        sim: The simulator on a clock that runs at wall speed (the autopilot's pace).
    """

    def __init__(self, sim: SimDriver) -> None:
        self.sim = sim
        self._last: tuple[float, float, float] | None = None  # time, distance, heading

    def step(self, throttle_us: int, steering_us: int) -> BodyReading:
        """Drive the simulator on the servo outputs to its clock's time; read GPS, compass, sonars."""
        self.sim.command(MotorCommand(throttle_us, steering_us, "ardupilot"))
        snapshot = self.sim.read()
        distance = snapshot.odometry.distance_m if snapshot.odometry is not None else 0.0
        heading = snapshot.heading.true_deg if snapshot.heading is not None else 0.0
        speed = turn = 0.0
        if self._last is not None and snapshot.time_s > self._last[0]:
            dt = snapshot.time_s - self._last[0]
            speed = (distance - self._last[1]) / dt
            turn = geo.wrap_180(heading - self._last[2]) / dt
        self._last = (snapshot.time_s, distance, heading)
        fix, sonar = snapshot.gps, snapshot.sonar
        ranges = (sonar.left_m, sonar.centre_m, sonar.right_m) if sonar is not None else NO_RANGES
        if fix is None:
            return BodyReading(None, None, 99.0, heading, speed, turn, ranges)
        return BodyReading(fix.lat_deg, fix.lon_deg, fix.accuracy_m, heading, speed, turn, ranges)

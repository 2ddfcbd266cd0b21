"""What the robot driver asks of a sensor source: the latest fix, compass reading and camera frame.

A source is anything that streams readings from a device or an app (the phone bridge, SensorServer,
an NMEA receiver, an OpenCV camera). It answers from memory and never blocks. A source whose link
closes or errors answers None from then on (until the link is back), so the tree holds the robot
neutral in the same tick instead of driving on a held reading until it ages out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

from bt_nav.blackboard.sensors import CameraFrame, GpsFix, SonarRanges

RECONNECT_FIRST_S = 0.5
"""Wall seconds a source waits before its first attempt to reopen a lost link; doubled after each failure."""
RECONNECT_MAX_S = 5.0
"""The longest wait between a source's attempts to reopen a lost link, wall seconds (one policy for all)."""

North = Literal["magnetic", "true"]
"""Which north a compass reading is measured from: a magnetometer's, or a GNSS compass's true north."""


@dataclass(frozen=True, slots=True)
class CompassReading:
    """A heading as the sensor measured it, clockwise from its north, before any declination.

    Args:
        heading_deg: The heading in degrees (any real value; the driver wraps it to [0, 360)).
        north: `magnetic` for a magnetometer (the driver adds the declination), `true` for a GNSS
            compass or an autopilot that applied it already (the driver adds nothing).
        time_s: Clock time of the reading, in seconds.
    """

    heading_deg: float
    north: North
    time_s: float


class SensorSource(Protocol):
    """A source of GPS fixes, compass readings and/or camera frames (None where it has none)."""

    def start(self) -> None:
        """Open links and start receiving (raises `DriverError` naming the device if it cannot)."""
        ...

    def latest_gps(self) -> GpsFix | None:
        """The latest fix, `fresh=False` when stale; None with no fix or while the link is down."""
        ...

    def latest_heading(self) -> CompassReading | None:
        """The latest compass reading; None with none or while the link is down."""
        ...

    def latest_camera(self) -> CameraFrame | None:
        """The latest camera frame; None with none or while the link is down."""
        ...

    def close(self) -> None:
        """Stop receiving and release links (idempotent, never raises)."""
        ...


class SonarSource(Protocol):
    """A source of the three forward range readings (the IOIO board's sonars, an autopilot's rangefinders)."""

    def latest_sonar(self) -> SonarRanges | None:
        """The latest ranges in metres (inf: no echo); None with none or while the link is down."""
        ...


class Navigator(Protocol):
    """An autopilot that drives to a position by itself (ArduPilot's GUIDED mode)."""

    def guide_to(self, lat_deg: float, lon_deg: float) -> None:
        """Drive to this position with the autopilot's own navigation (sent again on every step)."""
        ...

    def manual(self) -> None:
        """Back to taking pulses (MANUAL), neutral."""
        ...


class MotorBoard(Protocol):
    """What drives the robot's throttle and steering: an IOIO board, an autopilot."""

    def open(self) -> object:
        """Connect and set up with the outputs neutral (raises `DriverError` naming the port)."""
        ...

    def set_pulses(self, throttle_us: int, steering_us: int) -> None:
        """Command RC pulses; raises `LinkDown` while the link is down (outputs stopped)."""
        ...

    def neutral(self, reason: str) -> None:
        """Throttle and steering to neutral now; safe at any time, never raises."""
        ...

    def close(self) -> None:
        """Neutral, then release the link (idempotent)."""
        ...

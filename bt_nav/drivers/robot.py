"""The real robot behind the `Driver` protocol: a motor board plus a sensor source for each reading.

`RobotDriver` composes a `MotorBoard` (RC pulses out: an `IoioBoard`) with one source per role (GPS,
heading, camera: a phone app, an NMEA receiver, an OpenCV camera; sonar: the IOIO board's three
sonars through `IoioSonars`, converted from inches to metres; one source may fill several roles). A
magnetometer's heading gets the World Magnetic Model declination at the latest fix's position added; a
true heading (GNSS compass) gets none, and its magnetic value is derived for the log. No heading is
reported before the first fix. Every fault ends with the motors neutral: `stop()` never raises, the
board's watchdog stops the robot when commands cease, and `close()` stops before it releases links.
"""

from __future__ import annotations

import datetime as dt
import logging
from dataclasses import dataclass

from bt_nav import geo
from bt_nav.blackboard.command import MotorCommand
from bt_nav.blackboard.sensors import GpsFix, Heading, SensorSnapshot, SonarRanges
from bt_nav.clock import Clock, WallClock
from bt_nav.drivers.ioio import IoioBoard
from bt_nav.drivers.sources import MotorBoard, Navigator, SensorSource, SonarSource
from bt_nav.errors import DriverError

log = logging.getLogger(__name__)

METRES_PER_INCH = 0.0254


@dataclass(frozen=True)
class SensorRoles:
    """Which source gives each reading; one source may fill several roles, a role may stay empty.

    Args:
        gps: The source of position fixes.
        heading: The source of compass readings (magnetic or true).
        camera: The source of camera frames.
    """

    gps: SensorSource | None = None
    heading: SensorSource | None = None
    camera: SensorSource | None = None
    sonar: SonarSource | None = None

    @property
    def sources(self) -> tuple[SensorSource, ...]:
        """Each distinct fix, heading or camera source once, in role order (to start and close each once)."""
        unique: dict[int, SensorSource] = {}
        for source in (self.gps, self.heading, self.camera):
            if source is not None:
                unique.setdefault(id(source), source)
        return tuple(unique.values())


class IoioSonars:
    """The IOIO board's three analog sonars as a `SonarSource`, in metres."""

    def __init__(self, board: IoioBoard) -> None:
        self._board = board

    def latest_sonar(self) -> SonarRanges | None:
        """The board's latest analog report converted from inches, or None before the first."""
        inches = self._board.sonar_inches()
        if inches is None:
            return None
        return SonarRanges(
            left_m=inches.left_in * METRES_PER_INCH,
            centre_m=inches.centre_in * METRES_PER_INCH,
            right_m=inches.right_in * METRES_PER_INCH,
            time_s=inches.time_s,
        )


class RobotDriver:
    """A robot as a `Driver`: a motor board and a source per sensor role.

    Args:
        board: The motor board (not yet opened): an `IoioBoard`, an autopilot.
        sensors: The source of each reading (None: an IOIO board's sonars and nothing else).
        clock: The control loop's clock, for snapshot times (default `WallClock`).
        survey_date: Date for the magnetic declination (default: today, local date).
        heading_offset_deg: The robot's heading minus the heading sensor's (a sensor mounted askew).
        navigator: An autopilot that navigates by itself: a command with a goal (`MotorCommand.goal`)
            is handed to it instead of its pulses; any other command goes back to pulses.
    """

    def __init__(
        self,
        board: MotorBoard,
        sensors: SensorRoles | None = None,
        clock: Clock | None = None,
        survey_date: dt.date | None = None,
        heading_offset_deg: float = 0.0,
        navigator: Navigator | None = None,
    ) -> None:
        self._board = board
        self._navigator = navigator
        self._guiding = False
        if sensors is None:
            assert isinstance(board, IoioBoard), "only an IOIO board implies its sensors"
            sensors = SensorRoles(sonar=IoioSonars(board))
        self._sensors = sensors
        self._sources = self._sensors.sources
        self._clock: Clock = clock if clock is not None else WallClock()
        self._date = survey_date if survey_date is not None else dt.date.today()
        self._heading_offset_deg = heading_offset_deg
        self._last_fix_time_s: float | None = None
        self._position: tuple[float, float] | None = None

    def setup(self) -> None:
        """Open the board (handshake, neutral outputs) and start the sensor sources.

        Raises:
            DriverError: If the board or a source cannot be reached.
        """
        self._board.open()
        try:
            for source in self._sources:
                source.start()
        except DriverError:
            self.stop()
            raise

    def read(self) -> SensorSnapshot:
        """The latest readings of board and sources, at the current clock time."""
        gps = self._gps()
        return SensorSnapshot(
            time_s=self._clock.now(),
            gps=gps,
            heading=self._heading(),
            sonar=self._sensors.sonar.latest_sonar() if self._sensors.sonar is not None else None,
            camera=self._sensors.camera.latest_camera() if self._sensors.camera is not None else None,
        )

    def command(self, command: MotorCommand) -> None:
        """Send the command's throttle and steering pulses to the board (or its goal to the navigator).

        Raises:
            LinkDown: While the board's link is down or being set up again (its outputs are stopped);
                the control loop pauses the mission.
            DriverError: If the board was closed.
        """
        navigator = self._navigator
        if navigator is not None and command.goal is not None:
            navigator.guide_to(command.goal.lat_deg, command.goal.lon_deg)
            self._guiding = True
            return
        if navigator is not None and self._guiding:
            navigator.manual()
            self._guiding = False
        self._board.set_pulses(command.throttle_us, command.steering_us)

    def stop(self) -> None:
        """Throttle and steering to neutral now; safe at any time, never raises."""
        self._board.neutral("stop requested")

    def close(self) -> None:
        """Stop, close the board (neutral, soft close) and the sources."""
        self.stop()
        try:
            self._board.close()
        finally:
            for source in self._sources:
                source.close()

    def _gps(self) -> GpsFix | None:
        fix = self._sensors.gps.latest_gps() if self._sensors.gps is not None else None
        if fix is None:
            self._last_fix_time_s = None
            return None
        self._position = (fix.lat_deg, fix.lon_deg)
        fresh = fix.fresh and fix.time_s != self._last_fix_time_s
        self._last_fix_time_s = fix.time_s
        return GpsFix(fix.lat_deg, fix.lon_deg, fix.accuracy_m, fix.time_s, fresh=fresh)

    def _heading(self) -> Heading | None:
        source = self._sensors.heading
        reading = source.latest_heading() if source is not None else None
        if reading is None or self._position is None:
            return None
        declination = geo.declination_deg(*self._position, self._date)
        measured_deg = reading.heading_deg + self._heading_offset_deg
        if reading.north == "magnetic":
            magnetic_deg, true_deg = measured_deg, measured_deg + declination
        else:
            magnetic_deg, true_deg = measured_deg - declination, measured_deg
        return Heading(geo.wrap_360(magnetic_deg), geo.wrap_360(true_deg), reading.time_s)

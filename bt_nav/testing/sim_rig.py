"""The real robot's driver stack against the simulator, for end-to-end tests without hardware.

The simulated robot's sonars feed a `FakeIoioBoard` on a pseudo-terminal; the `RobotDriver` talks to
that board through the real `IoioBoard` client (handshake, PWM, analog reports, watchdog), and the
pulses the fake decodes drive the simulated robot. The simulator's GPS and compass play the phone.
"""

from __future__ import annotations

import math
from pathlib import Path

from bt_nav.blackboard.command import PULSE_NEUTRAL_US, MotorCommand
from bt_nav.blackboard.sensors import CameraFrame, GpsFix, SensorSnapshot, SonarRanges
from bt_nav.clock import Clock
from bt_nav.drivers.ioio import IoioBoard, IoioConfig
from bt_nav.drivers.robot import IoioSonars, RobotDriver, SensorRoles
from bt_nav.drivers.sim import SimDriver
from bt_nav.drivers.sources import CompassReading
from bt_nav.testing.fake_ioio import FakeIoioBoard

NO_ECHO_IN = 254.0
"""What the robot's MaxBotix-class sonars report with nothing in range, in inches."""


def board_command(fake: FakeIoioBoard, config: IoioConfig) -> MotorCommand:
    """What the fake board puts out on the throttle and steering pins (neutral when silent)."""
    throttle = fake.pulse_us(config.throttle_pin)
    steering = fake.pulse_us(config.steering_pin)
    return MotorCommand(round(throttle or PULSE_NEUTRAL_US), round(steering or PULSE_NEUTRAL_US), "ioio")


def feed_sonars(fake: FakeIoioBoard, config: IoioConfig, sonar: SonarRanges) -> None:
    """Set the fake board's sonar inputs to simulated ranges (beyond range reads as no echo)."""
    pins = (config.sonar_left_pin, config.sonar_centre_pin, config.sonar_right_pin)
    for pin, range_m in zip(pins, (sonar.left_m, sonar.centre_m, sonar.right_m), strict=True):
        inches = NO_ECHO_IN if math.isinf(range_m) else min(NO_ECHO_IN, range_m / 0.0254)
        fake.set_sonar_inches(pin, inches, config.volts_per_inch)


def step_on_board(sim: SimDriver, fake: FakeIoioBoard, config: IoioConfig) -> SensorSnapshot:
    """Move the simulated robot to its clock's time on the fake board's pulses; feed the board its sonars.

    Returns:
        What the simulated robot measured (for the devices that play its phone, receiver or camera).
    """
    sim.command(board_command(fake, config))
    snapshot = sim.read()
    if snapshot.sonar is not None:
        feed_sonars(fake, config, snapshot.sonar)
    return snapshot


class _SimulatedPhone:
    """A `SensorSource` that hands on the simulator's latest GPS fix and magnetic heading."""

    def __init__(self) -> None:
        self.snapshot: SensorSnapshot | None = None

    def start(self) -> None:
        """Nothing to open."""

    def latest_gps(self) -> GpsFix | None:
        """The simulator's latest fix."""
        return self.snapshot.gps if self.snapshot else None

    def latest_heading(self) -> CompassReading | None:
        """The simulator's magnetic compass (the robot driver adds the declination)."""
        heading = self.snapshot.heading if self.snapshot else None
        return CompassReading(heading.magnetic_deg, "magnetic", heading.time_s) if heading else None

    def latest_camera(self) -> CameraFrame | None:
        """The simulator's camera frame, if one is attached."""
        return self.snapshot.camera if self.snapshot else None

    def close(self) -> None:
        """Nothing to release."""


class SimulatedRobotRig:
    """A `Driver`: `RobotDriver` + IOIO client + fake board, closed around the simulator.

    Args:
        sim: The simulator driver (its clock is the control loop's).
        clock: The control loop's clock.
        config: IOIO settings (the port is filled in with the fake board's pty).
        link_path: A stable path for the board's port, so it can power-cycle onto a new pty.
    """

    def __init__(
        self, sim: SimDriver, clock: Clock, config: IoioConfig | None = None, link_path: Path | None = None
    ) -> None:
        self.sim = sim
        self.fake = FakeIoioBoard(link_path=link_path)
        port = self.fake.start()
        self.config = (config or IoioConfig(url=port)).model_copy(update={"url": port})
        self.phone = _SimulatedPhone()
        self.board = IoioBoard(self.config)
        sensors = SensorRoles(
            gps=self.phone, heading=self.phone, camera=self.phone, sonar=IoioSonars(self.board)
        )
        self.robot = RobotDriver(self.board, sensors, clock=clock, survey_date=sim.simulation.world.date)

    def setup(self) -> None:
        """Handshake with the fake board; outputs neutral."""
        self.sim.setup()
        self.robot.setup()

    def read(self) -> SensorSnapshot:
        """Apply the board's pulses to the simulated robot, step it, feed its sonars to the board."""
        snapshot = step_on_board(self.sim, self.fake, self.config)
        self.phone.snapshot = snapshot
        robot = self.robot.read()
        return SensorSnapshot(robot.time_s, robot.gps, robot.heading, robot.sonar, robot.camera,
                              snapshot.odometry, snapshot.truth)  # fmt: skip

    def command(self, command: MotorCommand) -> None:
        """Send the command to the board over the pty."""
        self.robot.command(command)

    def stop(self) -> None:
        """Neutral at the board."""
        self.robot.stop()

    def close(self) -> None:
        """Close the robot driver and stop playing the board."""
        try:
            self.robot.close()
        finally:
            self.fake.stop()

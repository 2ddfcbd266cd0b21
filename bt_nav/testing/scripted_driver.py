"""A driver that plays scripted sensor snapshots and records every command, for control-loop tests."""

from __future__ import annotations

from collections.abc import Callable

from bt_nav.blackboard.command import MotorCommand
from bt_nav.blackboard.sensors import SensorSnapshot
from bt_nav.clock import Clock


class ScriptedDriver:
    """Implements `Driver`: `read()` returns `script(now)`; commands and stops are recorded.

    Args:
        clock: The clock the loop runs on (passed to the script).
        script: Returns the snapshot for a clock time.
    """

    def __init__(self, clock: Clock, script: Callable[[float], SensorSnapshot]) -> None:
        self.clock = clock
        self.script = script
        self.commands: list[MotorCommand] = []
        self.output = MotorCommand.neutral("driver")
        self.stops = 0
        self.setups = 0
        self.closed = False

    def setup(self) -> None:
        """Count the setup; outputs neutral."""
        self.setups += 1
        self.output = MotorCommand.neutral("setup")

    def read(self) -> SensorSnapshot:
        """The scripted snapshot at the current clock time."""
        return self.script(self.clock.now())

    def command(self, command: MotorCommand) -> None:
        """Record and apply a command."""
        self.commands.append(command)
        self.output = command

    def stop(self) -> None:
        """Outputs neutral."""
        self.stops += 1
        self.output = MotorCommand.neutral("stop")

    def close(self) -> None:
        """Mark the driver closed."""
        self.closed = True

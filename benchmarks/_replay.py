"""Shared by the benchmarks: record a control loop's sensor snapshots and replay them with no simulator."""

from __future__ import annotations

from bt_nav.blackboard.command import MotorCommand
from bt_nav.blackboard.events import Event
from bt_nav.blackboard.sensors import SensorSnapshot
from bt_nav.runner import StepRecord


class SnapshotRecorder:
    """Keeps every step's snapshot (a `LoopObserver`)."""

    def __init__(self) -> None:
        self.snapshots: list[SensorSnapshot] = []

    def on_event(self, event: Event) -> None:
        """Events are not needed."""

    def on_step(self, step: StepRecord) -> None:
        """Keep the snapshot the step read."""
        self.snapshots.append(step.snapshot)


class ReplayDriver:
    """A `Driver` that hands back recorded snapshots in order: the tree's work without a simulator."""

    def __init__(self, snapshots: list[SensorSnapshot]) -> None:
        self._snapshots = snapshots
        self._next = 0

    def setup(self) -> None:
        """Start from the first snapshot."""
        self._next = 0

    def read(self) -> SensorSnapshot:
        """The next recorded snapshot (the last one again once they run out)."""
        snapshot = self._snapshots[min(self._next, len(self._snapshots) - 1)]
        self._next += 1
        return snapshot

    def command(self, command: MotorCommand) -> None:
        """Commands go nowhere."""

    def stop(self) -> None:
        """Nothing to stop."""

    def close(self) -> None:
        """Nothing to release."""

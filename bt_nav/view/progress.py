"""A progress bar for runs without the live view: route progress, waypoints reached and skipped, sim time."""

from __future__ import annotations

import types

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from bt_nav.blackboard.events import Event
from bt_nav.blackboard.mission import Tally, WaypointOutcome
from bt_nav.clock import Clock, WallClock
from bt_nav.runner import StepRecord


class MissionProgress:
    """A `LoopObserver` showing the route's progress and its waypoints reached and skipped.

    The bar fills with the waypoints settled (reached, skipped or passed over by a shortcut); the counts
    beside it are the telemetry's and the closing line's, so a shortcut never reads as arrivals. Redrawn
    at most `max_rate_hz` times per wall second; use it as a context manager around the run.

    Args:
        console: The terminal to draw on.
        waypoints: Number of waypoints of the route.
        max_rate_hz: Most redraws per wall-clock second.
        wall_clock: The wall clock that paces redraws.
    """

    def __init__(
        self, console: Console, waypoints: int, max_rate_hz: float = 10.0, wall_clock: Clock | None = None
    ) -> None:
        self.progress = Progress(
            TextColumn("[bold]{task.description}"), BarColumn(),
            TextColumn("{task.fields[counts]} of {task.total:.0f}"),
            TextColumn("sim {task.fields[sim_s]:.0f} s"), TimeElapsedColumn(),
            console=console, auto_refresh=False,
        )  # fmt: skip
        self.task = self.progress.add_task("waypoints", total=waypoints, sim_s=0.0, counts=str(Tally()))
        self.min_interval_s = 1.0 / max_rate_hz
        self.wall_clock = wall_clock or WallClock()
        self._next_redraw_s = 0.0

    def __enter__(self) -> MissionProgress:
        self.progress.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        trace: types.TracebackType | None,
    ) -> None:
        self.progress.refresh()
        self.progress.stop()

    def on_event(self, event: Event) -> None:
        """Events change the bar through the mission state; nothing to do here."""

    def on_step(self, step: StepRecord) -> None:
        """Update the bar from the mission's records, at most `max_rate_hz` times per wall second."""
        now = self.wall_clock.now()
        if now < self._next_redraw_s and not step.mission.complete:
            return
        self._next_redraw_s = now + self.min_interval_s
        pending = sum(record.outcome is WaypointOutcome.PENDING for record in step.mission.records)
        settled = len(step.mission.records) - pending
        counts = str(step.mission.tally())
        self.progress.update(self.task, completed=settled, sim_s=step.t_s, counts=counts)
        self.progress.refresh()

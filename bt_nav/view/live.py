"""The refresh loop: control-loop observers that draw the live view or record it for replay.

`LiveView` keeps the latest step, builds a `ViewState` only when it redraws, and redraws at most
`max_rate_hz` times per second of wall time whatever the control rate, plus at the end of every step
with a mission event, at the console's current size. Its final frame leaves room under it for the
run's closing line and the prompt. Off a terminal it prints one plain line per event instead.
`ViewRecorder` logs a state once per clock second and once more at mission end, so a replay ends on
the state the mission ended in.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

from rich.cells import cell_len
from rich.console import Console, RenderableType
from rich.live import Live

from bt_nav.blackboard.events import MISSION_END, MISSION_START, Event
from bt_nav.clock import Clock, WallClock
from bt_nav.runner import StepRecord
from bt_nav.view.feed import EventFeed, render_event_line
from bt_nav.view.render import render_view
from bt_nav.view.state import ViewSampler

MISSION_EVENTS = frozenset(
    {MISSION_START, "arrival", "skip", "shortcut", "obstacle", "mission_complete", MISSION_END}
)
"""Events that redraw the view at the end of their step; others (commands, draws) wait for the next redraw.

A step's events reach observers before the step itself, so a redraw at the event would draw the tick's
tree and mission over the previous step's time (a target set in this tick "-0.1 s" ago)."""
_TIME_TOLERANCE_S = 1e-6  # clock times summed from 0.1 s periods drift by ~1e-15 s


class LiveView:
    """A `LoopObserver` drawing the tree, telemetry and map in a rich `Live` display.

    Use it as a context manager around the control loop's `run()`.

    Args:
        console: Where to draw, at its size; when it is not a terminal, one line per event is printed.
        speedup: Simulated seconds per wall second, shown in the telemetry (None: as fast as possible).
        max_rate_hz: Most redraws per wall-clock second.
        wall_clock: The wall clock that paces redraws.
    """

    def __init__(
        self,
        console: Console,
        speedup: float | None,
        max_rate_hz: float = 10.0,
        wall_clock: Clock | None = None,
    ) -> None:
        self.console = console
        self.sampler = ViewSampler(speedup)
        self.min_interval_s = 1.0 / max_rate_hz
        self.wall_clock = wall_clock or WallClock()
        self.refreshes = 0
        self.feed = EventFeed()
        self._step: StepRecord | None = None
        self._last_refresh_s: float | None = None
        self._redraw_due = False
        self._rows_after = 1  # lines left free under the final frame: the prompt's
        self._live = Live(console=console, auto_refresh=False) if console.is_terminal else None

    def __enter__(self) -> LiveView:
        if self._live is not None:
            self._live.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        trace: types.TracebackType | None,
    ) -> None:
        if self._live is not None:
            self._redraw(reserve=self._rows_after)
            self._live.stop()

    def leave_room_for(self, closing_line: str) -> None:
        """Keep room under the final frame for `closing_line` (printed once the view closed) and the prompt.

        The final frame is that much shorter than the console, so nothing of it scrolls off the screen.
        """
        width = max(self.console.size.width, 1)
        self._rows_after = -(-cell_len(closing_line) // width) + 1

    def on_event(self, event: Event) -> None:
        """Print the event's line off a terminal; on one, list it (mission events redraw after the step)."""
        names = () if self._step is None else tuple(wp.name for wp in self._step.mission.route)
        if self._live is None:
            line = render_event_line(event, names)
            self.console.print(line, markup=False, highlight=False, soft_wrap=True)
            return
        self.feed.add(event, names)
        self._redraw_due = self._redraw_due or event.name in MISSION_EVENTS

    def on_step(self, step: StepRecord) -> None:
        """Keep the step; redraw after a mission event or an interval of wall time after the last redraw."""
        self.sampler.observe(step)
        self._step = step
        last, now = self._last_refresh_s, self.wall_clock.now()
        if self._redraw_due or last is None or now - last >= self.min_interval_s:
            self._redraw()

    def frame(self, reserve: int = 0) -> RenderableType | None:
        """The view of the latest step at the console's size, less `reserve` lines at the bottom."""
        if self._step is None:
            return None
        state = self.sampler.sample(self._step)
        size = (self.console.size.width, max(self.console.size.height - reserve, 1))
        return render_view(state, self.feed.lines, size)

    def _redraw(self, reserve: int = 0) -> None:
        frame = self.frame(reserve)
        if self._live is None or frame is None:
            return
        self._live.update(frame, refresh=True)
        self._last_refresh_s = self.wall_clock.now()
        self._redraw_due = False
        self.refreshes += 1


class ViewRecorder:
    """A `LoopObserver` that hands a `ViewState.to_dict()` to a callback at most once per clock second.

    The run logger writes each one as a ``view`` event, which `bt_nav.view.replay` draws again. The
    last step's state is handed over at ``mission_end`` too (unless it already was), so the log ends on
    the state the mission ended in.

    Args:
        emit: Receives the clock time and the view state as a JSON-ready dict.
        interval_s: Least clock time between two states, seconds.
    """

    def __init__(self, emit: Callable[[float, dict[str, Any]], None], interval_s: float = 1.0) -> None:
        self.emit = emit
        self.interval_s = interval_s
        self.sampler = ViewSampler(speedup=None)
        self._last_t_s: float | None = None
        self._step: StepRecord | None = None
        self._emitted: StepRecord | None = None

    def on_event(self, event: Event) -> None:
        """At mission end, emit the last step's state if it was not emitted yet; other events: nothing."""
        if event.name == MISSION_END and self._step is not None and self._step is not self._emitted:
            self._emit(self._step)

    def on_step(self, step: StepRecord) -> None:
        """Emit the step's view state when `interval_s` of clock time has passed since the last one."""
        self.sampler.observe(step)
        if not self.sampler.ready:
            return
        self._step = step
        if self._last_t_s is None or step.t_s - self._last_t_s >= self.interval_s - _TIME_TOLERANCE_S:
            self._emit(step)

    def _emit(self, step: StepRecord) -> None:
        self._last_t_s, self._emitted = step.t_s, step
        self.emit(step.t_s, self.sampler.sample(step).to_dict())

"""Replay playback: the logged view states as frames on a clock, with pause, single steps and a seek.

A frame is a logged view state with the event lines logged up to it, so the events panel is always
in step with the clock shown. Playback follows the wall clock at a speed; space pauses and resumes,
the arrow keys step one frame back or forward (and pause), q quits. It ends on the last frame, which
carries the closing summary.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from bt_nav.blackboard.events import MISSION_END, MISSION_START, Event
from bt_nav.clock import Clock
from bt_nav.view.feed import EventFeed
from bt_nav.view.keys import BACK, FORWARD, PAUSE, QUIT, KeyReader
from bt_nav.view.render import closing_summary
from bt_nav.view.state import ViewState

MAX_REDRAW_HZ = 10.0
"""Most redraws per wall-clock second while playing."""


@dataclass(frozen=True, slots=True)
class Frame:
    """What the replay shows at one logged instant.

    Args:
        t_s: Log time of the frame.
        state: The view state logged then.
        events: Event lines logged up to then (folded, see `EventFeed`).
        end: The ``mission_end`` event, once logged.
        start_s: Log time of ``mission_start``.
    """

    t_s: float
    state: ViewState
    events: tuple[str, ...]
    end: Event | None
    start_s: float = 0.0

    def footer(self) -> tuple[str, ...]:
        """The closing summary once the mission has ended, else nothing."""
        return () if self.end is None else (closing_summary(self.state, self.end, self.start_s),)


def build_frames(entries: Sequence[tuple[Event, ViewState | None]]) -> list[Frame]:
    """Frames of a log's (event, state) entries; events after the last state get a final frame of their own.

    Args:
        entries: Each log line's event, with its parsed view state for ``view`` lines (None otherwise).
    """
    feed, frames = EventFeed(), []
    state: ViewState | None = None
    end: Event | None = None
    start_s = 0.0
    for event, view in entries:
        if view is not None:
            state = view
            frames.append(Frame(event.t_s, view, feed.lines, end, start_s))
            continue
        feed.add(event, () if state is None else tuple(wp.name for wp in state.waypoints))
        if event.name == MISSION_START:
            start_s = event.t_s
        if event.name == MISSION_END:
            end = event
    if frames and (frames[-1].events != feed.lines or frames[-1].end is not end):
        last = frames[-1]
        t_s = max(last.t_s, end.t_s if end else last.t_s)
        frames.append(Frame(t_s, last.state, feed.lines, end, start_s))
    return frames


def start_index(frames: Sequence[Frame], from_s: float | None) -> int:
    """The frame to start at: the last one at or before `from_s` (the first when None or earlier)."""
    if from_s is None:
        return 0
    return max((i for i, frame in enumerate(frames) if frame.t_s <= from_s), default=0)


class ReplayPlayer:
    """Plays frames on a wall clock, driven by command keys.

    Args:
        frames: The frames, in time order (at least one).
        speed: Log seconds per wall second (> 0); ``math.inf`` jumps straight to the end.
        keys: Where command keys come from (`NoKeys` when there is no terminal).
        wall: The wall clock playback follows (the one `keys` waits on).
        show: Draws a frame with the status line under it.
        start: Index of the first frame shown.
    """

    def __init__(
        self,
        frames: Sequence[Frame],
        speed: float,
        keys: KeyReader,
        wall: Clock,
        show: Callable[[Frame, str], None],
        start: int = 0,
    ) -> None:
        self.frames, self.speed, self.keys, self.wall, self.show = list(frames), speed, keys, wall, show
        self.index = min(max(start, 0), len(self.frames) - 1)
        self.playing = True
        self._anchor = (self.wall.now(), self.frames[self.index].t_s)

    def run(self) -> Frame:
        """Play until the last frame is shown while playing, or q; return the frame left on screen."""
        self._show()
        while not (self.playing and self.index == len(self.frames) - 1):
            command = self.keys.read(self._wait_s() if self.playing else None)
            if command == QUIT:
                break
            if command is None:
                self.index = self._due_index()
            elif command == PAUSE:
                self.playing = not self.playing
                self._anchor = (self.wall.now(), self.frames[self.index].t_s)
            elif command in (BACK, FORWARD):
                self.playing = False
                step = 1 if command == FORWARD else -1
                self.index = min(max(self.index + step, 0), len(self.frames) - 1)
            self._show()
        return self.frames[self.index]

    def status(self) -> str:
        """The status line: play state, speed, clock, and the keys (space offers what it does now)."""
        speed = "max" if math.isinf(self.speed) else f"{self.speed:g}x"
        state, space = ("playing", "pause") if self.playing else ("paused", "play")
        frame, last = self.frames[self.index], self.frames[-1]
        return (f"replay {state} {speed}  {frame.t_s:.1f} / {last.t_s:.1f} s  "
                f"space {space}  ←/→ step  q quit")  # fmt: skip

    def _log_time(self) -> float:
        wall0, log0 = self._anchor
        return log0 + (self.wall.now() - wall0) * self.speed

    def _wait_s(self) -> float:
        """Wall seconds until the next frame is due, but no less than one redraw interval."""
        if math.isinf(self.speed):
            return 0.0
        wall0, log0 = self._anchor
        due = wall0 + (self.frames[self.index + 1].t_s - log0) / self.speed
        return max(due - self.wall.now(), 1.0 / MAX_REDRAW_HZ)

    def _due_index(self) -> int:
        if math.isinf(self.speed):
            return len(self.frames) - 1
        now_s = self._log_time()
        due = [i for i in range(self.index, len(self.frames)) if self.frames[i].t_s <= now_s + 1e-9]
        return max(due, default=self.index)

    def _show(self) -> None:
        self.show(self.frames[self.index], self.status())

"""Replay a run's live view from its ``events.jsonl``, at real speed, faster, or as fast as possible.

Each line is a JSON object with ``t_s`` and ``event``; ``view`` events carry ``state``, a
`ViewState.to_dict()`. The whole file is checked before playback, so a bad line is reported at once
with its file and line number.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.live import Live

from bt_nav.blackboard.events import Event
from bt_nav.clock import WallClock
from bt_nav.errors import BtNavError, ConfigError
from bt_nav.logs.jsonl import read_events
from bt_nav.view.render import render_event_line, render_view
from bt_nav.view.state import ViewState

VIEW_EVENT = "view"
"""Name of the events that carry a `ViewState` in their ``state`` field."""
MAX_REDRAW_HZ = 10.0
"""Most redraws per wall-clock second."""


@dataclass(frozen=True, slots=True)
class LogEntry:
    """One line of an event log: an event, or a view state.

    Args:
        t_s: Clock time of the line.
        event: The event (for ``view`` lines, its fields hold the raw state).
        state: The parsed view state of a ``view`` line, else None.
    """

    t_s: float
    event: Event
    state: ViewState | None


def read_log(events_path: Path) -> list[LogEntry]:
    """Parse every line of an event log.

    Raises:
        BtNavError: The file cannot be read, or a line is malformed (named as ``file:line: ...``).
    """
    return [_entry(events_path, number, record) for number, record in read_events(events_path)]


def _entry(path: Path, number: int, record: object) -> LogEntry:
    try:
        if not isinstance(record, dict):
            raise BtNavError(f"Expected a JSON object, actually: {type(record).__name__}")
        fields = dict(record)
        t_s, name = float(fields.pop("t_s")), str(fields.pop("event"))
        state = ViewState.from_dict(fields["state"]) if name == VIEW_EVENT else None
    except KeyError as error:
        raise BtNavError(f"{path}:{number}: missing field {error}") from error
    except (ValueError, TypeError, BtNavError) as error:
        raise BtNavError(f"{path}:{number}: {error}") from error
    return LogEntry(t_s, Event(t_s, name, fields), state)


def replay(events_path: Path, speed: float, console: Console) -> None:
    """Draw a logged run again: the live view on a terminal, one line per event elsewhere.

    Args:
        events_path: The run's ``events.jsonl``.
        speed: Log seconds per wall second (> 0); ``math.inf`` replays without waiting.
        console: Where to draw.

    Raises:
        ConfigError: `speed` is not positive.
        BtNavError: The log cannot be read or has a malformed line.
    """
    if not speed > 0.0:
        raise ConfigError(f"Expected `speed` > 0, actually: {speed}")
    entries = read_log(events_path)
    if not console.is_terminal:
        for entry in _paced(entries, speed):
            if entry.state is None:
                console.print(render_event_line(entry.event), markup=False, highlight=False, soft_wrap=True)
        return
    _replay_live(entries, speed, console)


def _replay_live(entries: list[LogEntry], speed: float, console: Console) -> None:
    """Redraw at most `MAX_REDRAW_HZ` times per wall second, and once more at the end."""
    recent: deque[str] = deque(maxlen=6)
    state: ViewState | None = None
    shown_speed = None if math.isinf(speed) else speed
    wall, last_redraw_s = WallClock(), -math.inf
    with Live(console=console, auto_refresh=False) as live:
        for entry in _paced(entries, speed):
            if entry.state is not None:
                state = dataclasses.replace(entry.state, speedup=shown_speed)
            else:
                recent.append(render_event_line(entry.event))
            if state is not None and wall.now() - last_redraw_s >= 1.0 / MAX_REDRAW_HZ:
                live.update(render_view(state, tuple(recent)), refresh=True)
                last_redraw_s = wall.now()
        if state is not None:
            live.update(render_view(state, tuple(recent)), refresh=True)


def _paced(entries: list[LogEntry], speed: float) -> Iterator[LogEntry]:
    """Yield entries as their log time comes due at `speed`, on the wall clock."""
    if not entries:
        return
    clock, start_s = WallClock(), entries[0].t_s
    for entry in entries:
        if not math.isinf(speed):
            clock.sleep_until((entry.t_s - start_s) / speed)
        yield entry

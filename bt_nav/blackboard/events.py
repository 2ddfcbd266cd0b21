"""Structured mission events (arrival, skip, shortcut, obstacle, ...) and the log behaviours append to."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

MISSION_START, MISSION_END = "mission_start", "mission_end"
"""The names of the first and the last event of every mission (the control loop emits them)."""


@dataclass(frozen=True, slots=True)
class Event:
    """One thing that happened, at a clock time, with its fields (JSON-serialisable values).

    Args:
        t_s: Clock time in seconds.
        name: Event kind, e.g. ``arrival``, ``skip``, ``shortcut``, ``obstacle``, ``mission_complete``.
        fields: Event-specific values with units in their names.
    """

    t_s: float
    name: str
    fields: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """A flat JSON-ready mapping: ``t_s``, ``event`` and the fields."""
        return {"t_s": self.t_s, "event": self.name, **self.fields}


class EventLog:
    """An append-only buffer of events, drained by the control loop after every tick."""

    def __init__(self) -> None:
        self._pending: list[Event] = []

    def emit(self, t_s: float, name: str, **fields: Any) -> Event:
        """Record an event and return it."""
        event = Event(t_s, name, fields)
        self._pending.append(event)
        return event

    def drain(self) -> list[Event]:
        """Return the events recorded since the last drain, oldest first, and forget them."""
        pending, self._pending = self._pending, []
        return pending

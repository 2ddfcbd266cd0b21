"""What every bt_nav behaviour shares: the injected clock and random streams, and blackboard access."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import py_trees
from py_trees.blackboard import Blackboard
from py_trees.common import Access

from bt_nav.blackboard.command import MotorCommand
from bt_nav.blackboard.events import EventLog
from bt_nav.blackboard.keys import EVENTS, MOTOR
from bt_nav.blackboard.mission import Waypoint
from bt_nav.clock import Clock
from bt_nav.errors import ConfigError
from bt_nav.randomness import RandomStreams


def take_clock(behaviour: py_trees.behaviour.Behaviour, kwargs: dict[str, Any]) -> Clock:
    """The `clock` passed to `tree.setup(clock=...)`; behaviours never read the system time."""
    clock = kwargs.get("clock")
    if not isinstance(clock, Clock):
        raise ConfigError(f"behaviour '{behaviour.name}' needs setup(clock=...), actually got: {clock!r}")
    return clock


def take_streams(behaviour: py_trees.behaviour.Behaviour, kwargs: dict[str, Any]) -> RandomStreams:
    """The `streams` passed to `tree.setup(streams=...)`, the source of every random draw."""
    streams = kwargs.get("streams")
    if not isinstance(streams, RandomStreams):
        raise ConfigError(f"behaviour '{behaviour.name}' needs setup(streams=...), actually got: {streams!r}")
    return streams


class DeclaredKeys:
    """A behaviour's declared blackboard keys, read and written straight from py_trees' storage.

    py_trees' client checks permissions and resolves the key's storage name on every get and set
    (microseconds each, several per tick); the keys a behaviour declares are fixed when it is built,
    so that is done once, here. Access stays as declared: an undeclared key raises as the client
    would. While py_trees' activity stream is on (a debugging aid), every access goes through the
    client so that the stream records it.

    Args:
        client: The behaviour's blackboard client.
    """

    def __init__(self, client: py_trees.blackboard.Client) -> None:
        self.client = client
        self._readable: dict[str, str] = {}
        self._writable: dict[str, str] = {}

    def declare(self, key: str, access: Access) -> None:
        """Register `key` with the client (READ or WRITE; WRITE also reads) and keep its storage name."""
        self.client.register_key(key, access=access)
        stored = self.client.remappings[Blackboard.absolute_name(self.client.namespace, key)]
        self._readable[key] = stored
        if access is not Access.READ:
            self._writable[key] = stored

    def get(self, key: str) -> Any:
        """The value of a declared key (KeyError while it is unset)."""
        if Blackboard.activity_stream is not None or key not in self._readable:
            return self.client.get(key)
        return Blackboard.storage[self._readable[key]]

    def exists(self, key: str) -> bool:
        """Whether a declared key holds a value."""
        return bool(self.client.exists(key))

    def set(self, key: str, value: Any) -> None:
        """Write a key declared with write access."""
        if Blackboard.activity_stream is not None or key not in self._writable:
            self.client.set(key, value)
        else:
            Blackboard.storage[self._writable[key]] = value


class LazyFeedback:
    """A `feedback_message` formatted when something reads it (a view, a snapshot), not on every tick.

    `say(template, *values)` keeps the template and the values of this tick; the text is built from
    them on read, so a tree that runs with no view shown formats nothing. Pass values, not objects
    that change, so a late read still shows this tick. Plain assignment of a string still works.
    """

    _feedback: tuple[str, tuple[object, ...]] = ("", ())

    @property
    def feedback_message(self) -> str:
        """The node's status line."""
        template, values = self._feedback
        return template.format(*values) if values else template

    @feedback_message.setter
    def feedback_message(self, message: str) -> None:
        self._feedback = (message, ())

    def say(self, template: str, *values: object) -> None:
        """Set the status line to `template.format(*values)`, formatted only when read."""
        self._feedback = (template, values)


def take_add_observer(
    behaviour: py_trees.behaviour.Behaviour, kwargs: dict[str, Any]
) -> Callable[[Any], None]:
    """The `add_observer` passed to `tree.setup(add_observer=...)`: it registers a control-loop observer.

    A behaviour hands work that must not run inside `update()` (online learning) to an observer the
    control loop calls after every step.
    """
    add_observer = kwargs.get("add_observer")
    if not callable(add_observer):
        raise ConfigError(
            f"behaviour '{behaviour.name}' needs setup(add_observer=...) (the control loop passes it), "
            f"actually got: {add_observer!r}"
        )
    return add_observer  # type: ignore[no-any-return]


class NavBehaviour(LazyFeedback, py_trees.behaviour.Behaviour):
    """A behaviour with a blackboard client, the injected clock, and the event log.

    Subclasses declare their keys with `self.reads(...)` / `self.writes(...)` in `__init__`, and
    `self.emits()` if they append to the event log, so that declared access is what happens.

    Args:
        name: The node's name in the tree.
    """

    def __init__(self, name: str) -> None:
        super().__init__(name=name)
        self.board = DeclaredKeys(self.attach_blackboard_client(name=name))
        self.clock: Clock | None = None
        self.feedback_message = "not yet ticked"
        self._last_command: MotorCommand | None = None

    def reads(self, *keys: str) -> None:
        """Declare blackboard keys this behaviour reads."""
        for key in keys:
            self.board.declare(key, Access.READ)

    def writes(self, *keys: str) -> None:
        """Declare blackboard keys this behaviour writes."""
        for key in keys:
            self.board.declare(key, Access.WRITE)

    def emits(self) -> None:
        """Declare that this behaviour appends events to the blackboard's event log (`emit`)."""
        self.writes(EVENTS)

    def command(self, throttle_us: int, steering_us: int, goal: Waypoint | None = None) -> None:
        """Write a motor command in this behaviour's name (declare write access to the motor key).

        It holds for this tick only: the control loop starts every tick from neutral, so a behaviour
        that wants motion writes it on every tick it runs. Reuses the last command object while the
        pulses and the goal (`MotorCommand.goal`) stay the same, as they do on most ticks.
        """
        last = self._last_command
        if last is None or (last.throttle_us, last.steering_us, last.goal) != (
            throttle_us,
            steering_us,
            goal,
        ):
            self._last_command = last = MotorCommand(throttle_us, steering_us, self.name, goal)
        self.board.set(MOTOR, last)

    def release_motors(self) -> None:
        """Clear this behaviour's command from the blackboard (from `terminate()`): no command means stop.

        A command another behaviour wrote since is left alone; needs write access to the motor key.
        """
        current: MotorCommand | None = self.board.get(MOTOR) if self.board.exists(MOTOR) else None
        if current is not None and current.source == self.name and not current.is_neutral:
            self.board.set(MOTOR, MotorCommand.neutral(self.name))

    def setup(self, **kwargs: Any) -> None:
        """Take the clock from the tree's setup arguments."""
        self.clock = take_clock(self, kwargs)

    def now(self) -> float:
        """Current clock time in seconds."""
        if self.clock is None:
            raise ConfigError(f"behaviour '{self.name}' was ticked before setup(clock=...)")
        return self.clock.now()

    def emit(self, event: str, **fields: Any) -> None:
        """Append an event at the current clock time to the blackboard's event log (declare `emits()`)."""
        log: EventLog = self.board.get(EVENTS)
        log.emit(self.now(), event, behaviour=self.name, **fields)

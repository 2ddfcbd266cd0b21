"""The control loop: read sensors -> blackboard -> tick -> command -> driver -> events.

The order is docs/design.md#data-flow.

One loop owns that order for every driver, simulated or real, and always leaves the motors stopped:
on completion, on a time limit, on an exception in any behaviour, and on Ctrl-C. Each tick starts from
a neutral command: a behaviour that wants motion writes it that tick, so nothing latches. A driver
whose link drops (`LinkDown`) pauses the mission with the motors neutral; the patience clock stands
still through the pause (the time limit does not), and a pause longer than `link_grace_s` ends the
mission as `link_lost`.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import py_trees
from py_trees.common import Access

from bt_nav.behaviours.base import DeclaredKeys
from bt_nav.blackboard import keys
from bt_nav.blackboard.command import MotorCommand
from bt_nav.blackboard.events import MISSION_END, MISSION_START, Event, EventLog
from bt_nav.blackboard.mission import MissionState, Waypoint, WaypointRecord
from bt_nav.blackboard.sensors import Odometry, SensorSnapshot
from bt_nav.clock import Clock
from bt_nav.drivers.base import Driver
from bt_nav.errors import BehaviourError, BtNavError, ConfigError, LinkDown
from bt_nav.randomness import RandomStreams


@dataclass(frozen=True, slots=True)
class StepRecord:
    """What one control step saw and did, for views and track logs.

    Args:
        t_s: Clock time of the step.
        snapshot: The sensor snapshot read at the start of the step.
        command: The command sent to the driver.
        mission: The mission state after the tick (shared, mutable: copy what you keep).
        tree: The behaviour tree (for status snapshots).
    """

    t_s: float
    snapshot: SensorSnapshot
    command: MotorCommand
    mission: MissionState
    tree: py_trees.trees.BehaviourTree


class LoopObserver(Protocol):
    """Receives every event and every step of a control loop (logs, live views, recorders)."""

    def on_event(self, event: Event) -> None:
        """Called for each event, in order, as soon as the step that produced it ends."""
        ...

    def on_step(self, step: StepRecord) -> None:
        """Called after every control step."""
        ...


@dataclass(frozen=True, slots=True)
class MissionResult:
    """How a mission ended.

    Args:
        complete: True when the final waypoint was reached.
        reason: `complete`, `time_limit`, `link_lost`; `interrupted` or `fault` when `run()` re-raised.
        end_time_s: Clock time at the end.
        elapsed_s: Clock seconds from start to end.
        records: Per-waypoint records.
        events: Every event of the mission, in order.
        paused_s: Clock seconds spent paused by link drops.
        error: What went wrong, for `fault` and `link_lost`.
    """

    complete: bool
    reason: str
    end_time_s: float
    elapsed_s: float
    records: tuple[WaypointRecord, ...]
    events: tuple[Event, ...] = field(repr=False)
    paused_s: float = 0.0
    error: str | None = None


class ControlLoop:
    """Run a mission tree against a driver at a fixed control rate on an injected clock.

    Args:
        driver: The robot or simulator.
        root: The root of the mission tree.
        clock: The time source (a `SimClock` runs faster than real time).
        route: The waypoints of the mission.
        rate_hz: Control steps per clock second.
        seed: Seed of every random stream the tree draws from.
        observers: Receivers of events and steps.
        time_limit_s: End the mission (motors stopped) after this many clock seconds.
        link_grace_s: Longest link drop, in clock seconds, that pauses the mission rather than ends it.
    """

    def __init__(
        self,
        driver: Driver,
        root: py_trees.behaviour.Behaviour,
        clock: Clock,
        route: Sequence[Waypoint],
        rate_hz: float = 10.0,
        seed: int = 0,
        observers: Sequence[LoopObserver] = (),
        time_limit_s: float = 3600.0,
        link_grace_s: float = 2.0,
    ) -> None:
        if not rate_hz > 0.0:
            raise ConfigError(f"Expected `rate_hz` > 0, actually: {rate_hz}")
        if not time_limit_s > 0.0:
            raise ConfigError(f"Expected `time_limit_s` > 0, actually: {time_limit_s}")
        if not link_grace_s >= 0.0:
            raise ConfigError(f"Expected `link_grace_s` >= 0, actually: {link_grace_s}")
        self.driver = driver
        self.tree = py_trees.trees.BehaviourTree(root)
        self.clock = clock
        self.route = tuple(route)
        self.period_s = 1.0 / rate_hz
        self.streams = RandomStreams(seed)
        self.observers = tuple(observers)
        self.time_limit_s = time_limit_s
        self.link_grace_s = link_grace_s
        self.events = EventLog()
        self.board = DeclaredKeys(py_trees.blackboard.Client(name="ControlLoop"))
        for key in (keys.GPS, keys.HEADING, keys.SONAR, keys.CAMERA, keys.ODOMETRY, keys.MISSION,
                    keys.MOTOR, keys.EVENTS):  # fmt: skip
            self.board.declare(key, Access.WRITE)
        self._idle = MotorCommand.neutral("idle")
        self._last_command = MotorCommand.neutral("start")
        self._last_odometry: Odometry | None = None
        self._history: list[Event] = []
        self._paused_s = 0.0
        self._error: str | None = None
        self._start_s = clock.now()
        self._next_step_s = self._start_s
        self._mission = MissionState.start(self.route, self._start_s)
        self.result: MissionResult | None = None
        """How the last `run()` ended, set on every way out (also when it re-raised)."""

    def run(self) -> MissionResult:
        """Run until the mission completes, the time limit passes or the link is lost; motors end neutral.

        Ctrl-C and SIGTERM re-raise (reason `interrupted`), a fault re-raises (`fault`; an exception of a
        behaviour as `BehaviourError`); `self.result` holds the result in every case.
        """
        self.start()
        while not self.step():
            pass
        assert self.result is not None, "step() returns True only with a result"
        return self.result

    def start(self) -> None:
        """Set up the tree and the driver and log the start; then `step()` runs one control period.

        `run()` is `start()` then `step()` until it returns True; a runner that steps many loops in
        lockstep (`bt_nav.experiments.lockstep`) calls the same two.
        """
        self._start_s = self.clock.now()
        self._mission = MissionState.start(self.route, self._start_s)
        self._next_step_s = self._start_s
        self._prepare_blackboard(self._mission)
        self._guarded(self._begin)

    def step(self) -> bool:
        """One control period (read, tick, command, log, then wait for the next); True once it has ended.

        On the way out, however it ends, the motors are stopped and `self.result` says how (a fault or an
        interrupt re-raises as in `run()`).
        """
        reason = self._guarded(self._step)
        if reason is None:
            return False
        self.result = self._finish(self._mission, self._start_s, reason)
        return True

    def _guarded(self, work: Callable[[], str | None]) -> str | None:
        """Run part of the mission; on an exception end the mission (`fault`/`interrupted`) and re-raise."""
        try:
            return work()
        except (KeyboardInterrupt, SystemExit):
            self.result = self._finish(self._mission, self._start_s, "interrupted")
            raise
        except BtNavError as error:
            self._error = str(error)
            self.result = self._finish(self._mission, self._start_s, "fault")
            raise
        except Exception as error:
            wrapped = BehaviourError(_raising_behaviour(error.__traceback__), error)
            self._error = str(wrapped)
            self.result = self._finish(self._mission, self._start_s, "fault")
            raise wrapped from error

    def _begin(self) -> None:
        self.tree.setup(clock=self.clock, streams=self.streams, add_observer=self.add_observer)
        self.driver.setup()
        self._emit(self._start_s, MISSION_START, waypoints=len(self.route), seed=self.streams.seed)

    def add_observer(self, observer: LoopObserver) -> None:
        """Add an observer; behaviours get this as `setup(add_observer=...)` (online learning uses it)."""
        self.observers = (*self.observers, observer)

    def _finish(self, mission: MissionState, start_s: float, reason: str) -> MissionResult:
        """Stop the motors, log the end, and say how the mission ended."""
        self._shut_down()
        end_s = self.clock.now()
        fields = {"error": self._error} if self._error is not None else {}
        self._emit(end_s, MISSION_END, reason=reason, complete=mission.complete, **fields)
        return MissionResult(
            complete=mission.complete,
            reason=reason,
            end_time_s=end_s,
            elapsed_s=end_s - start_s,
            records=tuple(mission.records),
            events=tuple(self._history),
            paused_s=self._paused_s,
            error=self._error,
        )

    def _prepare_blackboard(self, mission: MissionState) -> None:
        for key in (keys.GPS, keys.HEADING, keys.SONAR, keys.CAMERA, keys.ODOMETRY):
            self.board.set(key, None)
        self.board.set(keys.MISSION, mission)
        self.board.set(keys.MOTOR, MotorCommand.neutral("start"))
        self.board.set(keys.EVENTS, self.events)

    def _step(self) -> str | None:
        """One control period: the reason the mission ended, or None while it goes on."""
        mission = self._mission
        now = self.clock.now()
        try:
            snapshot = self.driver.read()
            self._publish(snapshot, mission)
            self.board.set(keys.MOTOR, self._idle)  # no command this tick means stop
            self.tree.tick()
            if mission.complete:  # once more at the same instant: the finish branch runs and shows
                self.board.set(keys.MOTOR, self._idle)
                self.tree.tick()
            command: MotorCommand = self.board.get(keys.MOTOR)
            self.driver.command(command)
        except LinkDown as error:
            self._flush_events()
            if not self._ride_out(mission, error):
                return "link_lost"
            self._next_step_s = self.clock.now()
            return None
        self._note_command(now, command)
        self._flush_events()
        if self.observers:
            step = StepRecord(now, snapshot, command, mission, self.tree)
            for observer in self.observers:
                observer.on_step(step)
        if mission.complete:
            return "complete"
        if now - self._start_s >= self.time_limit_s:
            return "time_limit"
        self._next_step_s += self.period_s
        self.clock.sleep_until(self._next_step_s)
        return None

    def _ride_out(self, mission: MissionState, error: LinkDown) -> bool:
        """Hold neutral through a link drop: True once the driver takes commands again within the grace."""
        down_s = self.clock.now()
        neutral = MotorCommand.neutral("link_down")
        self._note_command(down_s, neutral)
        self._emit(down_s, "link_paused", error=str(error), grace_s=self.link_grace_s)
        self.driver.stop()
        next_try_s = down_s
        while True:
            next_try_s += self.period_s
            self.clock.sleep_until(next_try_s)
            now = self.clock.now()
            try:
                self.driver.command(neutral)  # accepted only once the link is up and set up again
            except LinkDown as still_down:
                if now - down_s >= self.link_grace_s:
                    self._error = (
                        f"link down for {now - down_s:.2f} s (grace {self.link_grace_s} s): {still_down}"
                    )
                    self._emit(now, "link_lost", paused_s=round(now - down_s, 3), error=str(still_down))
                    return False
                continue
            mission.pause(now - down_s)
            self._paused_s += now - down_s
            self._emit(now, "link_resumed", paused_s=round(now - down_s, 3))
            return True

    def _publish(self, snapshot: SensorSnapshot, mission: MissionState) -> None:
        self.board.set(keys.GPS, snapshot.gps)
        self.board.set(keys.HEADING, snapshot.heading)
        self.board.set(keys.SONAR, snapshot.sonar)
        self.board.set(keys.CAMERA, snapshot.camera)
        self.board.set(keys.ODOMETRY, snapshot.odometry)
        odometry = snapshot.odometry
        if odometry is not None:
            if self._last_odometry is not None:
                mission.accumulate(
                    odometry.distance_m - self._last_odometry.distance_m,
                    odometry.energy_j - self._last_odometry.energy_j,
                )
            self._last_odometry = odometry

    def _note_command(self, now: float, command: MotorCommand) -> None:
        last = self._last_command
        if (command.throttle_us, command.steering_us) != (last.throttle_us, last.steering_us):
            self.events.emit(
                now, "command", throttle_us=command.throttle_us, steering_us=command.steering_us,
                source=command.source,
            )  # fmt: skip
        self._last_command = command

    def _emit(self, t_s: float, name: str, **fields: object) -> None:
        self.events.emit(t_s, name, **fields)
        self._flush_events()

    def _flush_events(self) -> None:
        for event in self.events.drain():
            self._history.append(event)
            for observer in self.observers:
                observer.on_event(event)

    def _shut_down(self) -> None:
        """Log the final neutral command, stop the motors whatever else fails, release driver and tree."""
        try:
            self._note_command(self.clock.now(), MotorCommand.neutral("shutdown"))
            self._flush_events()
        finally:
            self._stop_and_close()

    def _stop_and_close(self) -> None:
        try:
            self.driver.stop()
        finally:
            try:
                self.driver.close()
            finally:
                self.tree.interrupt()


def _raising_behaviour(trace: types.TracebackType | None) -> str:
    """Name of the innermost behaviour on the traceback, i.e. the one whose code raised."""
    name = "<control loop>"
    while trace is not None:
        owner = trace.tb_frame.f_locals.get("self")
        if isinstance(owner, py_trees.behaviour.Behaviour):
            name = owner.name
        trace = trace.tb_next
    return name

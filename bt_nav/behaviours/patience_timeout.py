"""PatienceTimeout: a stochastic decorator that gives up on a target as p(wait|t) says.

The model and when it applies: docs/design.md#the-patience-model and docs/design.md#mission-rules.
"""

from __future__ import annotations

from typing import Any

import py_trees
from py_trees.common import Access, Status

from bt_nav.behaviours.base import DeclaredKeys, LazyFeedback, take_clock, take_streams
from bt_nav.blackboard import keys
from bt_nav.blackboard.events import EventLog
from bt_nav.blackboard.mission import Leg, MissionState
from bt_nav.clock import Clock
from bt_nav.errors import ConfigError
from bt_nav.patience import PatienceDecision, PatienceModel


class PatienceTimeout(LazyFeedback, py_trees.decorators.Decorator):
    """Fail the child when patience runs out on a patience-governed target; pass through otherwise.

    While the child is RUNNING and the target is neither the final waypoint nor a shortcut target, the
    decorator asks the patience decision "quit now?" with the clock time since the target was set. On
    "quit" it marks the give-up in the mission state, stops the child and returns FAILURE (the parent
    then chooses a shortcut, recorded as patience's skip). A FAILURE of the child passes through unmarked,
    so a shortcut after it is recorded as a failure, not a skip of patience's. The decision restarts
    whenever the target changes (arrival or skip). Every draw is logged as an event.

    Args:
        child: The behaviour that drives to the target.
        model: The patience parameters (serotonin level, interval, mode).
        name: Node name.
    """

    def __init__(
        self, child: py_trees.behaviour.Behaviour, model: PatienceModel, name: str = "PatienceTimeout"
    ) -> None:
        super().__init__(name=name, child=child)
        self.model = model
        self.board = DeclaredKeys(self.attach_blackboard_client(name=name))
        self.board.declare(keys.MISSION, Access.WRITE)  # marks the give-up (`MissionState.give_up`)
        self.board.declare(keys.EVENTS, Access.WRITE)
        self.board.declare(keys.PATIENCE, Access.WRITE)
        self.clock: Clock | None = None
        self.decision: PatienceDecision | None = None
        self._target_key: Leg | None = None
        self.feedback_message = "not yet ticked"

    def setup(self, **kwargs: Any) -> None:
        """Take the clock and this node's random stream from the tree's setup arguments."""
        self.clock = take_clock(self, kwargs)
        self.decision = self.model.decision(take_streams(self, kwargs).generator(f"patience/{self.name}"))

    def update(self) -> Status:
        """Pass the child's status through, or FAILURE when a decision instant says give up."""
        if self.clock is None or self.decision is None:
            raise ConfigError(f"behaviour '{self.name}' was ticked before setup(clock=..., streams=...)")
        mission: MissionState = self.board.get(keys.MISSION)
        self._follow_target(mission)
        if self.decorated.status != Status.RUNNING or not mission.patience_governed:
            self.feedback_message = "exempt from patience" if not mission.patience_governed else "passing"
            return self.decorated.status
        elapsed = mission.time_on_target(self.clock.now())
        drawn = len(self.decision.draws)
        quit_now = self.decision.should_quit(elapsed)
        self._log_draws(drawn, mission)
        if quit_now:
            mission.give_up()
            self.board.set(keys.MISSION, mission)  # recorded in py_trees' activity stream as this write
            self.feedback_message = f"patience ran out after {self.decision.quit_time_s:.0f} s"
            return Status.FAILURE
        self.say("waiting {:.0f} s", elapsed)  # short enough for a narrow tree panel; p(wait) is telemetry's
        return Status.RUNNING

    def _follow_target(self, mission: MissionState) -> None:
        """Restart the decision when the target changes (the clock restarts on arrival and on skip)."""
        assert self.decision is not None
        if mission.leg != self._target_key:
            self._target_key = mission.leg
            self.decision.reset()
            self.board.set(keys.PATIENCE, self.decision)

    def _log_draws(self, already_logged: int, mission: MissionState) -> None:
        assert self.decision is not None and self.clock is not None
        if len(self.decision.draws) == already_logged:  # most ticks fall between decision instants
            return
        log: EventLog = self.board.get(keys.EVENTS)
        target = mission.target_index
        for draw in self.decision.draws[already_logged:]:
            fields = {"waypoint": target, "elapsed_s": draw.t_s, "survival": draw.survival, "u": draw.u}
            log.emit(self.clock.now(), "patience_draw", **fields)
            if draw.quit:
                log.emit(self.clock.now(), "skip", behaviour=self.name, **fields)

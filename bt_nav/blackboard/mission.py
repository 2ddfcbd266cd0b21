"""Mission state: the route, the current target and what happened at every waypoint.

The rules it keeps are docs/design.md#mission-rules.

`MissionState` is the one mutable blackboard entry; it changes only through its methods, which the
mission behaviours call, so every change is also an event.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Literal

from bt_nav.errors import ConfigError


@dataclass(frozen=True, slots=True)
class Waypoint:
    """A route point on WGS84.

    Args:
        lat_deg: Latitude in degrees.
        lon_deg: Longitude in degrees.
        name: Label for logs and views (``WP1`` ... by default).
    """

    lat_deg: float
    lon_deg: float
    name: str = ""


class WaypointOutcome(StrEnum):
    """What became of a waypoint in a trial: `PASSED` ones lay between a skip and its shortcut target."""

    PENDING = "pending"
    REACHED = "reached"
    SKIPPED = "skipped"
    PASSED = "passed"

    @classmethod
    def _missing_(cls, value: object) -> WaypointOutcome | None:
        """Read `not_targeted`, the name of `PASSED` in logs and stores written before it was renamed."""
        return cls.PASSED if value == "not_targeted" else None


class SkipReason(StrEnum):
    """Why a waypoint was skipped: patience gave up on it, or the behaviour driving to it failed."""

    PATIENCE = "patience"
    FAILURE = "failure"


@dataclass(frozen=True, slots=True)
class Tally:
    """How many waypoints were reached, skipped by patience, and left after the drive to them failed."""

    reached: int = 0
    skipped: int = 0
    failed: int = 0

    def __str__(self) -> str:
        """``4 reached, 1 skipped`` (``, 1 failed`` only when a drive failed), as every view counts."""
        text = f"{self.reached} reached, {self.skipped} skipped"
        return f"{text}, {self.failed} failed" if self.failed else text


@dataclass(slots=True)
class WaypointRecord:
    """Per-waypoint bookkeeping: outcome, time spent heading to it, where the robot gave up.

    Args:
        index: Position in the route (0-based).
        outcome: Reached, skipped, still pending, or passed over by a shortcut.
        time_on_target_s: Clock seconds spent with this waypoint as the target, less link pauses.
        skip_time_s: Seconds on target when patience ran out (None unless patience gave up on it).
        skip_reason: Why it was skipped (None unless skipped): only `PATIENCE` skips are the paper's.
        distance_m: Distance driven while this waypoint was the target.
        energy_j: Energy spent while this waypoint was the target.
        shortcut_target: True when it became the target through a shortcut.
    """

    index: int
    outcome: WaypointOutcome = WaypointOutcome.PENDING
    time_on_target_s: float = 0.0
    skip_time_s: float | None = None
    skip_reason: SkipReason | None = None
    distance_m: float = 0.0
    energy_j: float = 0.0
    shortcut_target: bool = False


Mode = Literal["route", "shortcut"]
Leg = tuple[int, float]
"""A mission leg: the target's route index and the clock time it became the target."""


@dataclass(slots=True)
class MissionState:
    """Where the mission stands.

    Args:
        route: The waypoints, in visiting order (at least one).
        target_index: Index of the current target; equals ``len(route)`` once complete.
        mode: ``route`` while following waypoints in order, ``shortcut`` while heading to a shortcut.
        target_set_time_s: Clock time at which the current target was set (patience counts from it).
        records: One record per waypoint.
        paused_on_target_s: Clock seconds of link pauses since the target was set; the patience clock
            (`time_on_target`) stands still through them.
        patience_ran_out: True once patience gave up on the current target (`give_up`): a skip of it is
            then patience's, any other one follows a failure of the behaviour driving to it.
    """

    route: tuple[Waypoint, ...]
    target_index: int = 0
    mode: Mode = "route"
    target_set_time_s: float = 0.0
    records: list[WaypointRecord] = field(default_factory=list)
    paused_on_target_s: float = 0.0
    patience_ran_out: bool = False

    def __post_init__(self) -> None:
        if not self.route:
            raise ConfigError("Expected `route` to have at least one waypoint, actually: none")
        self.route = tuple(
            wp if wp.name else Waypoint(wp.lat_deg, wp.lon_deg, f"WP{i + 1}")
            for i, wp in enumerate(self.route)
        )
        if not self.records:
            self.records = [WaypointRecord(i) for i in range(len(self.route))]

    @classmethod
    def start(cls, route: tuple[Waypoint, ...], now_s: float) -> MissionState:
        """A fresh mission heading for the first waypoint from time `now_s`."""
        return cls(route=route, target_set_time_s=now_s)

    @property
    def complete(self) -> bool:
        """True once the final waypoint has been reached."""
        return self.target_index >= len(self.route)

    @property
    def target(self) -> Waypoint | None:
        """The current target waypoint (None once complete)."""
        return None if self.complete else self.route[self.target_index]

    @property
    def leg(self) -> Leg:
        """Which leg the mission is on; it changes on every arrival and skip, even back to an index."""
        return self.target_index, self.target_set_time_s

    @property
    def is_final_target(self) -> bool:
        """True when the current target is the last waypoint of the route."""
        return self.target_index == len(self.route) - 1

    @property
    def patience_governed(self) -> bool:
        """Patience applies unless the target is the final waypoint or a shortcut target."""
        return not self.complete and not self.is_final_target and self.mode == "route"

    def tally(self) -> Tally:
        """The waypoints reached, skipped by patience and left after a failure so far."""
        reached = skipped = failed = 0
        for record in self.records:
            if record.outcome is WaypointOutcome.REACHED:
                reached += 1
            elif record.outcome is WaypointOutcome.SKIPPED:
                if record.skip_reason is SkipReason.FAILURE:
                    failed += 1
                else:
                    skipped += 1
        return Tally(reached, skipped, failed)

    def time_on_target(self, now_s: float) -> float:
        """Seconds since the current target was set, less the link pauses since then."""
        return now_s - self.target_set_time_s - self.paused_on_target_s

    def pause(self, paused_s: float) -> None:
        """Take a link pause of `paused_s` clock seconds off the patience clock of the current target."""
        self.paused_on_target_s += paused_s

    def give_up(self) -> None:
        """Patience ran out on the current target: the skip that follows is a give-up, not a failure."""
        self.patience_ran_out = True

    def _close_target(self, now_s: float, outcome: WaypointOutcome) -> WaypointRecord:
        record = self.records[self.target_index]
        record.outcome = outcome
        record.time_on_target_s = self.time_on_target(now_s)
        return record

    def mark_reached(self, now_s: float) -> WaypointRecord:
        """Record arrival at the current target and move on to the next waypoint in order."""
        record = self._close_target(now_s, WaypointOutcome.REACHED)
        self.target_index += 1
        self.mode = "route"
        self.target_set_time_s, self.paused_on_target_s, self.patience_ran_out = now_s, 0.0, False
        return record

    def mark_skipped(self, now_s: float, new_target_index: int) -> WaypointRecord:
        """Leave the current target for the later waypoint `new_target_index`.

        The skip is patience's when it gave up on the target (`give_up`), with the time on target as its
        skip time; otherwise the behaviour driving to it failed, and there is no skip time.
        """
        if not self.target_index < new_target_index < len(self.route):
            raise ConfigError(
                f"Expected a shortcut target after {self.target_index} and before "
                f"{len(self.route)}, actually: {new_target_index}"
            )
        record = self._close_target(now_s, WaypointOutcome.SKIPPED)
        record.skip_reason = SkipReason.PATIENCE if self.patience_ran_out else SkipReason.FAILURE
        record.skip_time_s = record.time_on_target_s if self.patience_ran_out else None
        for passed in self.records[self.target_index + 1 : new_target_index]:
            passed.outcome = WaypointOutcome.PASSED
        self.target_index = new_target_index
        self.records[new_target_index].shortcut_target = True
        self.mode = "shortcut"
        self.target_set_time_s, self.paused_on_target_s, self.patience_ran_out = now_s, 0.0, False
        return record

    def accumulate(self, distance_m: float, energy_j: float) -> None:
        """Charge distance and energy driven since the last step to the current target."""
        if not self.complete:
            record = self.records[self.target_index]
            record.distance_m += distance_m
            record.energy_j += energy_j

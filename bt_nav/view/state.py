"""What the live view shows, as a frozen, JSON-ready snapshot taken after a control step.

A `ViewState` is built from a `StepRecord` and a py_trees `SnapshotVisitor` (whose `visited` map keeps
the status each node returned in this tick, so a child cancelled by its decorator in the same tick still
shows what it did; docs/design.md#working-with-py_trees). It holds plain values only, so it can be
logged as JSON and replayed.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import py_trees
from py_trees.common import Status

from bt_nav.behaviours.patience_timeout import PatienceTimeout
from bt_nav.blackboard.mission import MissionState, Waypoint, WaypointOutcome
from bt_nav.blackboard.sensors import GpsFix, SensorSnapshot
from bt_nav.errors import BtNavError
from bt_nav.geo import distance_and_bearing
from bt_nav.patience import PatienceDecision
from bt_nav.runner import StepRecord

Behaviour = py_trees.behaviour.Behaviour
LatLon = tuple[float, float]


@dataclass(frozen=True, slots=True)
class TreeRow:
    """One node of the tree as drawn: pre-order, with its depth.

    Args:
        depth: Nesting depth (0 for the root).
        name: Node name.
        kind: Node class name (``Selector``, ``PatienceTimeout``, ...).
        status: Status name the node returned this tick (``INVALID`` when it was not ticked).
        feedback: The node's feedback message.
        on_running_branch: True when the node returned RUNNING this tick (root to tip).
    """

    depth: int
    name: str
    kind: str
    status: str
    feedback: str
    on_running_branch: bool


@dataclass(frozen=True, slots=True)
class DrawView:
    """The latest patience draw on the current target.

    Args:
        t_s: Decision instant, seconds on target.
        survival: S(t) at that instant.
        u: The uniform draw.
        quit: True when the draw said give up.
    """

    t_s: float
    survival: float
    u: float
    quit: bool


@dataclass(frozen=True, slots=True)
class WaypointView:
    """A route waypoint and what became of it.

    Args:
        name: Waypoint label (``WP1``, ...).
        lat_deg: Latitude in degrees.
        lon_deg: Longitude in degrees.
        outcome: A `WaypointOutcome` value (``pending``, ``reached``, ``skipped``, ``passed``).
    """

    name: str
    lat_deg: float
    lon_deg: float
    outcome: str


@dataclass(frozen=True, slots=True)
class Telemetry:
    """Position, target and mission counters at one step; None where a sensor had nothing.

    Args:
        lat_deg: GPS latitude in degrees.
        lon_deg: GPS longitude in degrees.
        east_m: True east of the world's reference point, metres (simulator only).
        north_m: True north of the world's reference point, metres (simulator only).
        target_index: Index of the target waypoint (None once the mission is complete).
        target_name: Name of the target waypoint (empty once complete).
        distance_m: Geodesic distance from the GPS fix to the target, metres.
        bearing_deg: Forward azimuth from the GPS fix to the target, degrees from true north.
        heading_deg: True compass heading, degrees.
        time_on_target_s: Clock seconds since the target was set.
        p_wait: p(wait|t) at the time on target, when patience governs the target.
        last_draw: The latest patience draw on this target.
        skips: Waypoints skipped by patience so far.
        arrivals: Waypoints reached so far.
        energy_j: Energy spent so far, joules.
        driven_m: Distance driven so far, metres.
        mode: ``route`` or ``shortcut``.
        throttle_us: Throttle pulse sent this step, µs.
        steering_us: Steering pulse sent this step, µs.
        failures: Waypoints left after the drive to them failed (not patience's skips).
    """

    lat_deg: float | None
    lon_deg: float | None
    east_m: float | None
    north_m: float | None
    target_index: int | None
    target_name: str
    distance_m: float | None
    bearing_deg: float | None
    heading_deg: float | None
    time_on_target_s: float
    p_wait: float | None
    last_draw: DrawView | None
    skips: int
    arrivals: int
    energy_j: float
    driven_m: float
    mode: str
    throttle_us: int
    steering_us: int
    failures: int = 0  # after the fields of logs written before it was counted


@dataclass(frozen=True, slots=True)
class ViewState:
    """Everything the view draws at one instant.

    Args:
        t_s: Clock time of the step, seconds.
        speedup: Simulated seconds per wall second (None: as fast as possible, or the real robot).
        tree: The tree's nodes, pre-order.
        telemetry: Position, target and counters.
        waypoints: The route, with outcomes.
        track: Recent GPS fixes as (lat, lon) degrees, oldest first.
    """

    t_s: float
    speedup: float | None
    tree: tuple[TreeRow, ...]
    telemetry: Telemetry
    waypoints: tuple[WaypointView, ...]
    track: tuple[LatLon, ...]

    @classmethod
    def from_step(
        cls,
        step: StepRecord,
        visitor: py_trees.visitors.SnapshotVisitor,
        speedup: float | None,
        track: Sequence[LatLon] = (),
    ) -> ViewState:
        """Snapshot a control step.

        Args:
            step: The step just completed.
            visitor: A snapshot visitor attached to ``step.tree`` (its `visited` is this tick's).
            speedup: Simulated seconds per wall second, for display.
            track: Recent (lat, lon) fixes to draw (see `TrackBuffer`).

        Returns:
            The view state.
        """
        root = step.tree.root
        return cls(
            t_s=step.t_s,
            speedup=speedup,
            tree=_mission_root(tuple(_tree_rows(root, visitor.visited)), step.mission),
            telemetry=_telemetry(step, _patience_decision(root)),
            waypoints=_waypoints(step.mission),
            track=tuple(track),
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready mapping (nested dicts and lists)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ViewState:
        """Rebuild a state from `to_dict` output (e.g. parsed back from JSON).

        Raises:
            BtNavError: A field is missing, unknown or of the wrong shape.
        """
        try:
            telemetry = dict(data["telemetry"])
            draw = telemetry.pop("last_draw")
            return cls(
                t_s=float(data["t_s"]),
                speedup=None if data["speedup"] is None else float(data["speedup"]),
                tree=tuple(TreeRow(**row) for row in data["tree"]),
                telemetry=Telemetry(**telemetry, last_draw=None if draw is None else DrawView(**draw)),
                waypoints=tuple(  # the outcome read as a `WaypointOutcome`, so old logs' names still load
                    WaypointView(**{**wp, "outcome": WaypointOutcome(wp["outcome"]).value})
                    for wp in data["waypoints"]
                ),
                track=tuple((float(lat), float(lon)) for lat, lon in data["track"]),
            )
        except (KeyError, TypeError, ValueError) as error:
            raise BtNavError(f"Expected a view state, actually: {type(error).__name__}: {error}") from error


class TrackBuffer:
    """The most recent fresh GPS fixes, for the map.

    Args:
        max_points: How many fixes to keep.
    """

    def __init__(self, max_points: int = 600) -> None:
        self._points: deque[LatLon] = deque(maxlen=max_points)

    def add(self, snapshot: SensorSnapshot) -> None:
        """Keep the snapshot's GPS fix if it is fresh."""
        fix = snapshot.gps
        if fix is not None and fix.fresh:
            self._points.append((fix.lat_deg, fix.lon_deg))

    @property
    def points(self) -> tuple[LatLon, ...]:
        """The kept fixes, oldest first."""
        return tuple(self._points)


class ViewSampler:
    """Turns control steps into view states: owns the snapshot visitor and the track.

    The visitor is attached to the loop's tree at the first step it sees, so that step's tree rows
    show as not ticked; every later step shows what each node returned. Once the mission is complete
    the bearing shown is the last known one, to the final target from the last fix before arrival.

    Args:
        speedup: Simulated seconds per wall second, for display.
        max_track_points: How many recent GPS fixes the map keeps.
    """

    def __init__(self, speedup: float | None, max_track_points: int = 600) -> None:
        self.speedup = speedup
        self.visitor = py_trees.visitors.SnapshotVisitor()
        self.track = TrackBuffer(max_track_points)
        self._last_leg: tuple[GpsFix, Waypoint] | None = None

    def observe(self, step: StepRecord) -> None:
        """Note a step: attach the visitor to its tree if needed, extend the track, keep the last leg."""
        if self.visitor not in step.tree.visitors:
            step.tree.visitors.append(self.visitor)
        self.track.add(step.snapshot)
        target, fix = step.mission.target, step.snapshot.gps
        if target is not None and fix is not None:
            self._last_leg = (fix, target)

    @property
    def ready(self) -> bool:
        """True once the visitor has seen a tick (the first observed step is not drawn from it)."""
        return bool(self.visitor.visited)

    def sample(self, step: StepRecord) -> ViewState:
        """The view state of a step already observed."""
        state = ViewState.from_step(step, self.visitor, self.speedup, self.track.points)
        if state.telemetry.target_index is not None or self._last_leg is None:
            return state
        fix, target = self._last_leg
        _, bearing = distance_and_bearing(fix.lat_deg, fix.lon_deg, target.lat_deg, target.lon_deg)
        return replace(state, telemetry=replace(state.telemetry, bearing_deg=bearing))


def _walk(node: Behaviour, depth: int = 0) -> Iterator[tuple[int, Behaviour]]:
    yield depth, node
    for child in node.children:
        yield from _walk(child, depth + 1)


def _tree_rows(root: Behaviour, visited: Mapping[Any, Status]) -> Iterator[TreeRow]:
    for depth, node in _walk(root):
        status = visited.get(node.id, Status.INVALID)
        yield TreeRow(
            depth=depth,
            name=node.name,
            kind=type(node).__name__,
            status=status.name,
            feedback=node.feedback_message,
            on_running_branch=status == Status.RUNNING,
        )


def _mission_root(rows: tuple[TreeRow, ...], mission: MissionState) -> tuple[TreeRow, ...]:
    """The root's row as RUNNING while the mission goes on, its feedback saying what the tick returned.

    The root returns SUCCESS in the tick that chooses a shortcut (its navigate branch succeeded), which
    would read as the mission's end; only the finish branch of a complete mission ends it.
    """
    if not rows or mission.complete or rows[0].status in ("RUNNING", "INVALID"):
        return rows
    root = rows[0]
    feedback = f"tick returned {root.status}"
    return (replace(root, status="RUNNING", feedback=feedback, on_running_branch=True), *rows[1:])


def _patience_decision(root: Behaviour) -> PatienceDecision | None:
    """The decision of the tree's first set-up `PatienceTimeout` (the one governing the target)."""
    for _, node in _walk(root):
        if isinstance(node, PatienceTimeout) and node.decision is not None:
            return node.decision
    return None


def _telemetry(step: StepRecord, decision: PatienceDecision | None) -> Telemetry:
    mission, fix, heading = step.mission, step.snapshot.gps, step.snapshot.heading
    target = mission.target
    distance = bearing = None
    if fix is not None and target is not None:
        distance, bearing = distance_and_bearing(fix.lat_deg, fix.lon_deg, target.lat_deg, target.lon_deg)
    on_target = mission.time_on_target(step.t_s)
    if not mission.patience_governed:
        decision = None
    last = decision.draws[-1] if decision is not None and decision.draws else None
    tally = mission.tally()
    return Telemetry(
        lat_deg=None if fix is None else fix.lat_deg,
        lon_deg=None if fix is None else fix.lon_deg,
        east_m=step.snapshot.truth.get("east_m"),
        north_m=step.snapshot.truth.get("north_m"),
        target_index=None if target is None else mission.target_index,
        target_name="" if target is None else target.name,
        distance_m=distance,
        bearing_deg=bearing,
        heading_deg=None if heading is None else heading.true_deg,
        time_on_target_s=on_target,
        p_wait=None if decision is None else decision.survival_at(on_target),
        last_draw=None if last is None else DrawView(last.t_s, last.survival, last.u, last.quit),
        skips=tally.skipped,
        arrivals=tally.reached,
        energy_j=sum(record.energy_j for record in mission.records),
        driven_m=sum(record.distance_m for record in mission.records),
        mode=mission.mode,
        throttle_us=step.command.throttle_us,
        steering_us=step.command.steering_us,
        failures=tally.failed,
    )


def _waypoints(mission: MissionState) -> tuple[WaypointView, ...]:
    return tuple(
        WaypointView(wp.name, wp.lat_deg, wp.lon_deg, record.outcome.value)
        for wp, record in zip(mission.route, mission.records, strict=True)
    )

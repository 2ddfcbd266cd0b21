"""The default mission tree and its bookkeeping leaves, ticked over scripted sensors."""

from __future__ import annotations

from py_trees.common import Status

from bt_nav.behaviours import AdvanceWaypoint, MissionComplete, Stop
from bt_nav.blackboard.mission import WaypointOutcome
from bt_nav.patience import PatienceModel
from bt_nav.testing import BehaviourHarness, expect_statuses, tick_until
from bt_nav.tree import create_mission_tree
from tests.geometry import ORIGIN, line_route, offset

ROUTE = line_route(3)


def test_advance_waypoint_records_arrival_then_completion() -> None:
    harness = BehaviourHarness(AdvanceWaypoint(), route=ROUTE[:2])
    harness.clock.advance(12.0)
    expect_statuses(harness, [(None, Status.SUCCESS), (None, Status.SUCCESS), (None, Status.FAILURE)])
    assert [e.name for e in harness.log] == ["arrival", "arrival", "mission_complete"]
    assert harness.mission.records[0].time_on_target_s == 12.0
    assert harness.command.is_neutral


def test_mission_complete_and_stop() -> None:
    harness = BehaviourHarness(MissionComplete(), route=ROUTE[:1])
    assert harness.tick() == Status.FAILURE
    harness.mission.mark_reached(0.0)
    assert harness.tick() == Status.SUCCESS
    stop = BehaviourHarness(Stop())
    assert stop.tick() == Status.SUCCESS
    assert stop.command.is_neutral


def test_mission_complete_counts_reached_and_skipped_waypoints_as_the_telemetry_does() -> None:
    harness = BehaviourHarness(MissionComplete(), route=line_route(4))
    harness.mission.mark_reached(1.0)
    harness.mission.give_up()  # patience ran out on WP2
    harness.mission.mark_skipped(70.0, 3)  # WP2 skipped, WP3 passed over: the target index is 3
    assert harness.tick() == Status.FAILURE
    assert harness.root.feedback_message == "1 reached, 1 skipped"
    harness.mission.mark_reached(90.0)
    assert harness.tick() == Status.SUCCESS
    assert harness.root.feedback_message == "complete: 2 reached, 1 skipped"


def test_default_tree_completes_a_route_in_order() -> None:
    harness = BehaviourHarness(
        create_mission_tree(PatienceModel.for_serotonin("low")), route=ROUTE, period_s=1.0
    )
    position = {"m": 0.0}

    def advance(h: BehaviourHarness) -> None:
        position["m"] += 2.0
        h.gps(*offset(*ORIGIN, 0.0, position["m"])).heading(0.0)

    tick_until(harness, lambda h: h.mission.complete, max_s=200.0, before_tick=advance)
    assert [e.fields["waypoint"] for e in harness.events_named("arrival")] == [0, 1, 2]
    assert all(r.outcome == WaypointOutcome.REACHED for r in harness.mission.records)
    assert harness.tick() == Status.SUCCESS
    assert harness.command.is_neutral


def test_default_tree_skips_an_unreachable_waypoint_and_reaches_the_shortcut() -> None:
    route = line_route(4)
    harness = BehaviourHarness(
        create_mission_tree(PatienceModel.for_serotonin("low")), route=route, period_s=0.5
    )
    harness.gps(*ORIGIN).heading(0.0)  # stuck at the start, 40 m from WP1
    tick_until(
        harness, lambda h: bool(h.events_named("shortcut")), max_s=300.0, before_tick=lambda h: h.gps(*ORIGIN)
    )
    (skip,) = harness.events_named("skip")
    (shortcut,) = harness.events_named("shortcut")
    assert shortcut.fields["skipped"] == 0 and shortcut.fields["skip_time_s"] == skip.fields["elapsed_s"]
    shortcut_target = harness.mission.target_index

    def at_target(h: BehaviourHarness) -> None:
        target = h.mission.target
        if target is not None:
            h.gps(target.lat_deg, target.lon_deg)

    tick_until(harness, lambda h: h.mission.complete, max_s=60.0, before_tick=at_target)
    records = harness.mission.records
    assert records[0].outcome == WaypointOutcome.SKIPPED
    assert records[shortcut_target].outcome == WaypointOutcome.REACHED
    assert records[shortcut_target].shortcut_target
    assert all(r.outcome == WaypointOutcome.PASSED for r in records[1:shortcut_target])
    assert len(harness.events_named("skip")) == 1

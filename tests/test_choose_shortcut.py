"""ChooseShortcut: uniform over later waypoints, marks the skip, restarts the target clock."""

from __future__ import annotations

import numpy as np
from py_trees.common import Status
from scipy.stats import chisquare

from bt_nav.behaviours import ChooseShortcut
from bt_nav.blackboard import keys
from bt_nav.blackboard.mission import MissionState, SkipReason, WaypointOutcome
from bt_nav.testing import BehaviourHarness
from tests.geometry import line_route

ROUTE = line_route(10)


def test_draws_are_uniform_over_later_waypoints_final_included() -> None:
    harness = BehaviourHarness(ChooseShortcut(), route=ROUTE, seed=4)
    targets = []
    for _ in range(4_000):
        mission = MissionState.start(ROUTE, harness.clock.now())
        mission.mark_reached(harness.clock.now())
        mission.mark_reached(harness.clock.now())  # now heading for WP3 (index 2)
        harness.set(keys.MISSION, mission)
        assert harness.tick() == Status.SUCCESS
        targets.append(mission.target_index)
    counts = np.bincount(targets, minlength=10)
    assert counts[:3].sum() == 0
    assert chisquare(counts[3:]).pvalue > 0.01


def test_records_the_skip_marks_the_shortcut_and_restarts_the_clock() -> None:
    harness = BehaviourHarness(ChooseShortcut(), route=ROUTE, start_s=0.0)
    harness.clock.advance(75.0)
    harness.mission.give_up()  # as PatienceTimeout does when patience runs out
    assert harness.tick() == Status.SUCCESS
    mission = harness.mission
    skipped = mission.records[0]
    assert skipped.outcome == WaypointOutcome.SKIPPED
    assert (skipped.skip_reason, skipped.skip_time_s) == (SkipReason.PATIENCE, 75.0)
    assert mission.mode == "shortcut"
    assert not mission.patience_governed
    assert mission.records[mission.target_index].shortcut_target
    assert all(r.outcome == WaypointOutcome.PASSED for r in mission.records[1 : mission.target_index])
    assert mission.target_set_time_s == 75.0
    (event,) = harness.events_named("shortcut")
    assert event.fields == {
        "behaviour": "ChooseShortcut", "skipped": 0, "target": mission.target_index, "reason": "patience",
        "skip_time_s": 75.0,
    }  # fmt: skip


def test_a_shortcut_without_a_give_up_is_a_failure_with_no_skip_time() -> None:
    harness = BehaviourHarness(ChooseShortcut(), route=ROUTE, start_s=0.0)
    harness.clock.advance(0.1)  # the drive failed at once: patience never decided anything
    assert harness.tick() == Status.SUCCESS
    skipped = harness.mission.records[0]
    assert (skipped.outcome, skipped.skip_reason, skipped.skip_time_s) == (
        WaypointOutcome.SKIPPED, SkipReason.FAILURE, None
    )  # fmt: skip
    (event,) = harness.events_named("shortcut")
    assert event.fields["reason"] == "failure" and "skip_time_s" not in event.fields
    assert not harness.mission.patience_ran_out  # the next target starts without a give-up


def test_fails_on_the_final_waypoint() -> None:
    route = line_route(2)
    harness = BehaviourHarness(ChooseShortcut(), route=route)
    harness.mission.mark_reached(0.0)
    assert harness.tick() == Status.FAILURE

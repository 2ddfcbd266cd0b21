"""The sonar reflex alone and over navigation."""

from __future__ import annotations

import pytest
from py_trees.common import Status

from bt_nav.behaviours import AvoidObstacle, ObstacleAhead
from bt_nav.patience import PatienceModel
from bt_nav.testing import BehaviourHarness, expect_statuses
from bt_nav.tree import create_mission_tree
from tests.geometry import ORIGIN, line_route, offset

FAR = float("inf")


def test_obstacle_ahead_is_a_condition() -> None:
    expect_statuses(
        BehaviourHarness(ObstacleAhead()),
        [
            (None, Status.FAILURE),  # no sonar reading yet
            (lambda h: h.sonar(1.0, 1.0, 1.0), Status.FAILURE),
            (lambda h: h.sonar(FAR, 0.25, FAR), Status.SUCCESS),
            (lambda h: h.sonar(FAR, 0.26, FAR), Status.FAILURE),
        ],
    )


@pytest.mark.parametrize(
    ("ranges", "throttle_us", "steering_us", "side"),
    [
        ((FAR, 0.2, FAR), 1500, 1500, "centre"),
        ((0.1, 0.2, 0.1), 1500, 1500, "centre"),
        ((0.2, FAR, FAR), 1600, 1600, "left"),
        ((FAR, FAR, 0.2), 1600, 1400, "right"),
        ((0.2, FAR, 0.2), 1600, 1600, "left"),
    ],
)
def test_reflex_commands(
    ranges: tuple[float, float, float], throttle_us: int, steering_us: int, side: str
) -> None:
    harness = BehaviourHarness(AvoidObstacle())
    harness.sonar(*ranges)
    assert harness.tick() == Status.RUNNING
    assert (harness.command.throttle_us, harness.command.steering_us) == (throttle_us, steering_us)
    assert [e.fields["side"] for e in harness.events_named("obstacle")] == [side]


def test_reflex_succeeds_once_clear_and_logs_each_new_side_once() -> None:
    harness = BehaviourHarness(AvoidObstacle(threshold_m=0.5))
    expect_statuses(
        harness,
        [
            (lambda h: h.sonar(0.4, FAR, FAR), Status.RUNNING),
            (None, Status.RUNNING),
            (lambda h: h.sonar(FAR, FAR, 0.4), Status.RUNNING),
            (lambda h: h.sonar(FAR, FAR, FAR), Status.SUCCESS),
        ],
    )
    assert [e.fields["side"] for e in harness.events_named("obstacle")] == ["left", "right"]


def test_a_lasting_centre_block_turns_toward_the_clearer_side() -> None:
    harness = BehaviourHarness(AvoidObstacle(escape_after_s=2.0), period_s=0.5)
    expect_statuses(harness, [(lambda h: h.sonar(0.2, 0.2, 0.1), Status.RUNNING)] * 4)
    assert harness.command.is_neutral
    harness.tick()
    assert (harness.command.throttle_us, harness.command.steering_us) == (1600, 1400)
    assert [e.fields["side"] for e in harness.events_named("obstacle")] == ["centre", "escape_left"]
    paper = BehaviourHarness(AvoidObstacle(escape_after_s=None))
    paper.sonar(FAR, 0.1, FAR)
    for _ in range(600):
        paper.tick()
    assert paper.command.is_neutral


def test_reflex_overrides_navigation_in_the_mission_tree() -> None:
    route = line_route(3)
    harness = BehaviourHarness(create_mission_tree(PatienceModel.for_serotonin("low")), route=route)
    harness.gps(*offset(*ORIGIN, 0.0, 1.0)).heading(90.0)  # navigation wants a left turn
    harness.tick()
    assert harness.command.steering_us == 1425
    harness.sonar(0.2, FAR, FAR)
    harness.tick()
    assert (harness.command.throttle_us, harness.command.steering_us) == (1600, 1600)
    assert harness.command.source == "AvoidObstacle"
    harness.sonar(FAR, 0.2, FAR)
    harness.tick()
    assert harness.command.is_neutral
    harness.sonar(FAR, FAR, FAR)
    harness.tick()
    assert harness.command.source == "GoToWaypoint"

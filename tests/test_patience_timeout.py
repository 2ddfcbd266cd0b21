"""PatienceTimeout through ticks: skip-time distribution, exemptions, restarts, logging."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from bt_nav.behaviours import PatienceTimeout
from bt_nav.blackboard import keys
from bt_nav.blackboard.mission import MissionState, SkipReason
from bt_nav.patience import PatienceModel
from bt_nav.testing import BehaviourHarness, tick_until
from tests.geometry import line_route

ROUTE = line_route(4)


def _decorated(level: str, period_s: float, seed: int = 0) -> BehaviourHarness:
    child = py_trees.behaviours.Running(name="Drive")
    return BehaviourHarness(
        PatienceTimeout(child, PatienceModel.for_serotonin(level)), route=ROUTE, seed=seed, period_s=period_s
    )


def _skip_times(harness: BehaviourHarness, runs: int) -> np.ndarray:
    times = np.empty(runs)
    for run in range(runs):
        start = harness.clock.now()
        harness.set(keys.MISSION, MissionState.start(ROUTE, start))  # a new target: the clock restarts
        while harness.tick() != Status.FAILURE:
            pass
        times[run] = harness.log[-1].fields["elapsed_s"]
    return times


@pytest.mark.parametrize("rate_hz", [2.0, 10.0])
@pytest.mark.parametrize(("level", "mean_s"), [("low", 71.1), ("high", 96.3)])
def test_skip_time_distribution_matches_the_model(level: str, mean_s: float, rate_hz: float) -> None:
    harness = _decorated(level, period_s=1.0 / rate_hz, seed=3)
    times = _skip_times(harness, 2_000)
    assert abs(times.mean() - mean_s) < 0.5
    skips = harness.events_named("skip")
    assert len(skips) == 2_000
    assert all(e.fields["u"] > e.fields["survival"] for e in skips)


def test_stops_the_child_when_patience_runs_out() -> None:
    harness = _decorated("low", period_s=1.0)
    child = harness.root.children[0]
    tick_until(harness, lambda h: h.root.status == Status.FAILURE, max_s=300.0)
    assert child.status == Status.INVALID
    assert harness.root.feedback_message.startswith("patience ran out after")


def test_never_skips_the_final_waypoint_or_a_shortcut_target() -> None:
    harness = _decorated("low", period_s=1.0)
    harness.mission.mark_skipped(0.0, new_target_index=2)  # a shortcut target
    for _ in range(600):
        assert harness.tick() == Status.RUNNING
    harness.mission.mark_reached(harness.clock.now())  # now the final waypoint
    for _ in range(600):
        assert harness.tick() == Status.RUNNING
    assert harness.events_named("patience_draw") == []
    assert harness.root.feedback_message == "exempt from patience"


def test_clock_restarts_on_arrival_and_on_skip() -> None:
    harness = _decorated("high", period_s=1.0)
    for _ in range(60):
        harness.tick()
    arrival_s = harness.clock.now()
    harness.mission.mark_reached(arrival_s)
    tick_until(harness, lambda h: h.root.status == Status.FAILURE, max_s=300.0)
    skip = harness.events_named("skip")[-1]
    assert skip.fields["waypoint"] == 1
    assert skip.fields["elapsed_s"] == pytest.approx(harness.clock.now() - 1.0 - arrival_s)
    on_wp1 = [
        d.fields["elapsed_s"] for d in harness.events_named("patience_draw") if d.fields["waypoint"] == 1
    ]
    assert on_wp1 == [float(k) for k in range(1, len(on_wp1) + 1)]
    harness.mission.mark_skipped(harness.clock.now(), new_target_index=2)
    harness.mission.mark_reached(harness.clock.now())  # shortcut target reached: WP4 is final, exempt
    assert harness.tick() == Status.RUNNING


def test_passes_child_success_and_failure_through() -> None:
    for child, expected in [
        (py_trees.behaviours.Success(name="Drive"), Status.SUCCESS),
        (py_trees.behaviours.Failure(name="Drive"), Status.FAILURE),
    ]:
        harness = BehaviourHarness(PatienceTimeout(child, PatienceModel()), route=ROUTE)
        assert harness.tick() == expected
        py_trees.blackboard.Blackboard.clear()


def test_a_give_up_is_marked_in_the_mission_and_a_failing_child_is_not() -> None:
    harness = BehaviourHarness(PatienceTimeout(py_trees.behaviours.Failure(name="Drive"), PatienceModel()),
                               route=ROUTE)  # fmt: skip
    assert harness.tick() == Status.FAILURE
    assert not harness.mission.patience_ran_out
    py_trees.blackboard.Blackboard.clear()
    harness = _decorated("low", period_s=1.0)
    tick_until(harness, lambda h: h.root.status == Status.FAILURE, max_s=300.0)
    assert harness.mission.patience_ran_out
    record = harness.mission.mark_skipped(harness.clock.now(), new_target_index=2)
    assert record.skip_reason is SkipReason.PATIENCE and record.skip_time_s is not None


def test_same_seed_same_skips_bit_for_bit() -> None:
    first = _skip_times(_decorated("low", 0.5, seed=9), 50)
    py_trees.blackboard.Blackboard.clear()
    second = _skip_times(_decorated("low", 0.5, seed=9), 50)
    np.testing.assert_array_equal(first, second)

"""GoToWaypoint through py_trees ticks on a fake clock."""

from __future__ import annotations

import pytest
from py_trees.common import Status

from bt_nav.behaviours import GoToWaypoint
from bt_nav.blackboard.mission import Waypoint
from bt_nav.errors import ConfigError
from bt_nav.policies.steering import ProportionalSteering
from bt_nav.testing import BehaviourHarness, expect_statuses
from tests.geometry import ORIGIN, offset

TARGET = Waypoint(*ORIGIN, name="WP1")


def _harness(**params: object) -> BehaviourHarness:
    return BehaviourHarness(GoToWaypoint(**params), route=(TARGET,))  # type: ignore[arg-type]


def _at(distance_m: float, bearing_from_target_deg: float = 180.0):
    lat, lon = offset(*ORIGIN, bearing_from_target_deg, distance_m)
    return lambda h: h.gps(lat, lon).heading(0.0)


def test_arrives_at_19_9_m_but_not_at_20_1_m() -> None:
    expect_statuses(
        _harness(),
        [(_at(30.0), Status.RUNNING), (_at(20.1), Status.RUNNING), (_at(19.9), Status.SUCCESS)],
    )


def test_arrival_radius_is_a_parameter() -> None:
    expect_statuses(_harness(arrival_radius_m=5.0), [(_at(6.0), Status.RUNNING), (_at(4.9), Status.SUCCESS)])


@pytest.mark.parametrize(
    ("heading_deg", "steering_us"),
    [(0.0, 1500), (5.0, 1500), (-9.0, 1500), (30.0, 1425), (-30.0, 1575), (179.0, 1425), (-179.0, 1575)],
)
def test_bang_bang_law_with_10_degree_dead_band(heading_deg: float, steering_us: int) -> None:
    harness = _harness()
    harness.gps(*offset(*ORIGIN, 180.0, 50.0)).heading(heading_deg % 360.0)  # target due north
    assert harness.tick() == Status.RUNNING
    assert harness.command.steering_us == steering_us
    assert harness.command.throttle_us == 1700


def test_turns_the_short_way_across_north() -> None:
    """Heading 350°, target bearing 10°: a right turn of +20°, not a left turn of 340°."""
    harness = _harness()
    lat, lon = offset(*ORIGIN, 190.0, 50.0)  # the target lies at bearing 10° from here
    harness.gps(lat, lon).heading(350.0)
    harness.tick()
    assert harness.command.steering_us == 1575
    harness.heading(30.0)
    harness.tick()
    assert harness.command.steering_us == 1425


def test_proportional_law_saturates_at_the_sharp_pulses() -> None:
    harness = _harness(steering=ProportionalSteering(dead_band_deg=2.0, gain_us_per_deg=2.0))
    harness.gps(*offset(*ORIGIN, 180.0, 50.0))
    for heading, expected in [(0.0, 1500), (350.0, 1516), (20.0, 1464), (270.0, 1600), (90.0, 1400)]:
        harness.heading(heading)
        harness.tick()
        assert harness.command.steering_us == expected


def test_stops_when_the_fix_goes_stale_and_resumes_on_a_fresh_one() -> None:
    harness = _harness(max_fix_age_s=2.0)
    harness.gps(*offset(*ORIGIN, 180.0, 50.0)).heading(0.0)
    harness.tick()
    assert harness.command.throttle_us == 1700
    for _ in range(25):  # 2.5 s without a new fix
        assert harness.tick() == Status.RUNNING
    assert harness.command.is_neutral
    assert "no fresh GPS fix" in harness.root.feedback_message
    harness.gps(*offset(*ORIGIN, 180.0, 49.0))
    harness.tick()
    assert harness.command.throttle_us == 1700


def test_logs_sensor_lost_once_when_the_fix_goes_stale_and_sensor_back_when_it_returns() -> None:
    harness = _harness(max_fix_age_s=2.0)
    harness.gps(*offset(*ORIGIN, 180.0, 50.0)).heading(0.0)
    for _ in range(40):  # 4 s without a new fix: lost once, after 2 s
        harness.tick()
    (lost,) = harness.events_named("sensor_lost")
    assert lost.t_s == pytest.approx(2.0, abs=0.11) and lost.fields["sensor"] == "gps"
    assert harness.events_named("sensor_back") == []
    harness.gps(*offset(*ORIGIN, 180.0, 49.0))
    harness.tick()
    (back,) = harness.events_named("sensor_back")
    assert back.fields["lost_s"] == pytest.approx(2.0, abs=0.11) and harness.command.throttle_us == 1700


def test_stops_before_the_first_fix() -> None:
    harness = _harness()
    assert harness.tick() == Status.RUNNING
    assert harness.command.is_neutral


def test_fails_with_no_target_left() -> None:
    harness = _harness()
    harness.mission.mark_reached(0.0)
    assert harness.tick() == Status.FAILURE


@pytest.mark.parametrize("params", [{"arrival_radius_m": 0.0}, {"max_fix_age_s": -1.0}])
def test_rejects_bad_parameters(params: dict[str, float]) -> None:
    with pytest.raises(ConfigError, match=next(iter(params))):
        GoToWaypoint(**params)  # type: ignore[arg-type]


def test_the_target_is_located_once_per_fix_position(monkeypatch: pytest.MonkeyPatch) -> None:
    """A fix read again (no longer fresh, or held by the phone) reuses the geodesic solve."""
    from bt_nav import geo
    from bt_nav.behaviours import navigation
    from bt_nav.blackboard.sensors import GpsFix

    solves = []
    solve = geo.distance_and_bearing
    monkeypatch.setattr(navigation.geo, "distance_and_bearing", lambda *a: solves.append(a) or solve(*a))
    tracker = navigation.TargetTracker()
    lat, lon = offset(*ORIGIN, 180.0, 50.0)
    first = tracker.locate(GpsFix(lat, lon, 3.0, 1.0, fresh=True), TARGET)
    again = tracker.locate(GpsFix(lat, lon, 4.0, 2.0, fresh=False), TARGET)
    assert len(solves) == 1 and again == first and first.distance_m == pytest.approx(50.0, abs=0.01)
    moved = tracker.locate(GpsFix(*offset(*ORIGIN, 180.0, 40.0), 3.0, 3.0, fresh=True), TARGET)
    assert len(solves) == 2 and moved.distance_m == pytest.approx(40.0, abs=0.01)

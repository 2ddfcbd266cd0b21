"""The control loop: order of work, events, and motors stopped on every way out."""

from __future__ import annotations

import py_trees
import pytest
from py_trees.common import Status

from bt_nav.behaviours.base import NavBehaviour
from bt_nav.blackboard.sensors import GpsFix, Heading, Odometry, SensorSnapshot
from bt_nav.clock import SimClock
from bt_nav.errors import BehaviourError, ConfigError
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop, StepRecord
from bt_nav.testing import ScriptedDriver
from bt_nav.tree import create_mission_tree
from tests.geometry import ORIGIN, line_route, offset

ROUTE = line_route(3, spacing_m=30.0)


def _driving_north(speed_mps: float):
    """A scripted robot that drives north along the route at a constant speed, GPS at 1 Hz."""

    def script(now: float) -> SensorSnapshot:
        fix_time = float(int(now))
        lat, lon = offset(*ORIGIN, 0.0, speed_mps * fix_time)
        return SensorSnapshot(
            time_s=now,
            gps=GpsFix(lat, lon, 3.0, fix_time, fresh=now == fix_time),
            heading=Heading(349.0, 0.0, now),
            odometry=Odometry(speed_mps * now, 10.0 * now),
        )

    return script


class Recorder:
    """Collects what the loop reports."""

    def __init__(self) -> None:
        self.events: list[str] = []
        self.steps: list[StepRecord] = []

    def on_event(self, event) -> None:
        self.events.append(event.name)

    def on_step(self, step: StepRecord) -> None:
        self.steps.append(step)


def _loop(
    driver: ScriptedDriver, clock: SimClock, root: py_trees.behaviour.Behaviour, **kw: object
) -> ControlLoop:
    return ControlLoop(driver, root, clock, ROUTE, **kw)  # type: ignore[arg-type]


def test_completes_the_route_and_ends_with_motors_stopped() -> None:
    clock = SimClock()
    driver = ScriptedDriver(clock, _driving_north(1.5))
    recorder = Recorder()
    result = _loop(driver, clock, create_mission_tree(PatienceModel()), observers=[recorder]).run()
    assert result.complete and result.reason == "complete"
    assert 60.0 - 20.0 / 1.5 - 1.0 < result.elapsed_s < 90.0 - 20.0 / 1.5 + 1.0
    assert driver.setups == 1 and driver.stops == 1 and driver.closed
    assert driver.output.is_neutral
    assert recorder.events[0] == "mission_start" and recorder.events[-1] == "mission_end"
    assert recorder.events.count("arrival") == 3
    assert "command" in recorder.events
    assert len(recorder.steps) == pytest.approx(result.elapsed_s * 10.0, abs=2)
    assert sum(r.distance_m for r in result.records) == pytest.approx(1.5 * result.elapsed_s, abs=0.2)


def test_runs_to_the_time_limit_and_stops() -> None:
    clock = SimClock()
    driver = ScriptedDriver(clock, _driving_north(0.0))
    result = _loop(driver, clock, create_mission_tree(PatienceModel()), time_limit_s=30.0).run()
    assert not result.complete and result.reason == "time_limit"
    assert result.elapsed_s == pytest.approx(30.0)
    assert driver.output.is_neutral


class Explodes(NavBehaviour):
    """Raises after a few ticks, like a buggy user behaviour."""

    def __init__(self) -> None:
        super().__init__("Exploder")
        self.ticks = 0

    def update(self) -> Status:
        self.ticks += 1
        if self.ticks > 5:
            raise ZeroDivisionError("boom")
        return Status.RUNNING


def test_an_exception_in_a_behaviour_stops_the_robot_and_names_the_behaviour() -> None:
    clock = SimClock()
    driver = ScriptedDriver(clock, _driving_north(1.0))
    tree = create_mission_tree(PatienceModel(), drive=py_trees.composites.Parallel(
        "DriveAndFail", policy=py_trees.common.ParallelPolicy.SuccessOnAll(),
        children=[Explodes(), py_trees.behaviours.Running("Idle")]))  # fmt: skip
    with pytest.raises(BehaviourError, match="behaviour 'Exploder' raised ZeroDivisionError: boom"):
        _loop(driver, clock, tree).run()
    assert driver.commands, "the robot was driving before the fault"
    assert driver.stops == 1 and driver.output.is_neutral and driver.closed


def test_ctrl_c_stops_the_robot() -> None:
    clock = SimClock()

    def script(now: float) -> SensorSnapshot:
        if now > 3.0:
            raise KeyboardInterrupt
        return _driving_north(1.0)(now)

    driver = ScriptedDriver(clock, script)
    with pytest.raises(KeyboardInterrupt):
        _loop(driver, clock, create_mission_tree(PatienceModel())).run()
    assert driver.output.is_neutral and driver.closed


def test_rejects_bad_rates() -> None:
    clock = SimClock()
    with pytest.raises(ConfigError, match="rate_hz"):
        _loop(
            ScriptedDriver(clock, _driving_north(1.0)),
            clock,
            create_mission_tree(PatienceModel()),
            rate_hz=0.0,
        )

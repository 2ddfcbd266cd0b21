"""LiveView: redraws paced by wall time whatever the control rate; plain lines off a terminal."""

from __future__ import annotations

import io
from typing import Any

import pytest
from rich.console import Console

from bt_nav.blackboard.events import Event
from bt_nav.blackboard.sensors import GpsFix, Heading, SensorSnapshot
from bt_nav.clock import SimClock
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop, LoopObserver, StepRecord
from bt_nav.testing import ScriptedDriver
from bt_nav.tree import create_mission_tree
from bt_nav.view.live import LiveView, ViewRecorder
from tests.geometry import ORIGIN, line_route


class StepKeeper:
    """Keeps the last steps of a short mission."""

    def __init__(self) -> None:
        self.steps: list[StepRecord] = []

    def on_event(self, event: Event) -> None:
        """Ignored."""

    def on_step(self, step: StepRecord) -> None:
        self.steps.append(step)


def _parked(now: float) -> SensorSnapshot:
    return SensorSnapshot(now, gps=GpsFix(*ORIGIN, 3.0, now), heading=Heading(0.0, 0.0, now))


def _run(observer: LoopObserver, time_limit_s: float = 3.0) -> None:
    """A short mission with a robot parked at the start, at 10 Hz."""
    clock = SimClock()
    tree = create_mission_tree(PatienceModel())
    ControlLoop(ScriptedDriver(clock, _parked), tree, clock, line_route(2), observers=[observer],
                time_limit_s=time_limit_s).run()  # fmt: skip


@pytest.fixture
def steps() -> list[StepRecord]:
    """Steps of a 3 s mission."""
    keeper = StepKeeper()
    _run(keeper)
    return keeper.steps


def _terminal() -> Console:
    return Console(file=io.StringIO(), record=True, width=120, force_terminal=True)


def test_a_thousand_fast_steps_cause_only_a_few_redraws(steps: list[StepRecord]) -> None:
    with LiveView(_terminal(), speedup=None) as view:
        for _ in range(1000):
            view.on_step(steps[-1])
    assert 1 <= view.refreshes <= 5


def test_redraws_follow_wall_time_at_ten_hertz(steps: list[StepRecord]) -> None:
    wall = SimClock()
    with LiveView(_terminal(), speedup=1.0, wall_clock=wall) as view:
        for _ in range(1000):  # 100 Hz control for 10 s of wall time
            view.on_step(steps[-1])
            wall.advance(0.01)
    assert 85 <= view.refreshes <= 101


def test_mission_events_redraw_at_the_end_of_their_step_and_commands_wait(steps: list[StepRecord]) -> None:
    wall = SimClock()
    console = _terminal()
    with LiveView(console, speedup=1.0, wall_clock=wall) as view:
        view.on_step(steps[-2])
        view.on_event(Event(1.0, "command", {"throttle_us": 1600}))
        view.on_event(Event(1.0, "arrival", {"waypoint": 0}))
        assert view.refreshes == 1  # a step's events reach observers before the step they belong to
        view.on_step(steps[-1])
        assert view.refreshes == 2
        view.on_event(Event(1.1, "command", {"throttle_us": 1500}))
        view.on_step(steps[-1])
        assert view.refreshes == 2
    assert "arrival" in console.export_text()


def test_off_a_terminal_it_prints_one_line_per_event(steps: list[StepRecord]) -> None:
    out = io.StringIO()
    console = Console(file=out, width=120)
    assert not console.is_terminal
    with LiveView(console, speedup=None) as view:
        for step in steps:
            view.on_step(step)
        for event in (Event(0.0, "mission_start", {"waypoints": 2}), Event(61.0, "skip", {"waypoint": 0})):
            view.on_event(event)
    assert out.getvalue().splitlines() == [
        "     0.0 s  mission_start    waypoints=2",
        "    61.0 s  skip             WP1",
    ]
    assert view.refreshes == 0


def test_the_recorder_emits_one_state_per_clock_second_and_the_last_at_mission_end() -> None:
    emitted: list[tuple[float, dict[str, Any]]] = []
    _run(ViewRecorder(lambda t_s, state: emitted.append((t_s, state))), time_limit_s=3.5)
    times = [t_s for t_s, _ in emitted]
    assert times == pytest.approx([0.1, 1.1, 2.1, 3.1, 3.5])
    assert {row["status"] for row in emitted[0][1]["tree"]} >= {"RUNNING", "FAILURE"}

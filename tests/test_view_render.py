"""Live view state and render functions, checked as text on a fixed-width recording console."""

from __future__ import annotations

import dataclasses
import json
import re
from dataclasses import dataclass

import pytest
from rich.console import Console, RenderableType

from bt_nav.blackboard.events import Event
from bt_nav.blackboard.sensors import GpsFix, Heading, Odometry, SensorSnapshot
from bt_nav.clock import SimClock
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop, StepRecord
from bt_nav.testing import ScriptedDriver
from bt_nav.tree import create_mission_tree
from bt_nav.view.feed import EventFeed, render_event_line
from bt_nav.view.map import render_legend, render_map
from bt_nav.view.render import render_telemetry, render_tree, render_view, view_geometry
from bt_nav.view.state import ViewSampler, ViewState, WaypointView
from tests.geometry import ORIGIN, line_route

ROUTE = line_route(3, spacing_m=30.0)


def _stuck_at_start(now: float) -> SensorSnapshot:
    """A robot that never moves: GPS at 1 Hz at the start, so patience must run out on WP1."""
    fix_time = float(int(now + 1e-9))
    return SensorSnapshot(
        time_s=now,
        gps=GpsFix(*ORIGIN, 3.0, fix_time, fresh=abs(now - fix_time) < 0.05),
        heading=Heading(349.0, 0.0, now),
        odometry=Odometry(0.0, 2.0 * now),
        truth={"east_m": 0.0, "north_m": 0.0},
    )


class SkipCatcher:
    """Samples the view at the step in which patience ran out, and at the first step with a fix."""

    def __init__(self) -> None:
        self.sampler = ViewSampler(speedup=10.0)
        self.skip_seen = False
        self.at_skip: ViewState | None = None
        self.early: ViewState | None = None

    def on_event(self, event: Event) -> None:
        self.skip_seen = self.skip_seen or event.name == "skip"

    def on_step(self, step: StepRecord) -> None:
        self.sampler.observe(step)
        if self.early is None and step.t_s >= 5.0:
            self.early = self.sampler.sample(step)
        if self.skip_seen and self.at_skip is None:
            self.at_skip = self.sampler.sample(step)


@dataclass(frozen=True)
class Samples:
    """View states of one mission: early on WP1, and at the step in which patience ran out."""

    early: ViewState
    at_skip: ViewState


@pytest.fixture(scope="module")
def samples() -> Samples:
    """One seeded mission on which patience runs out on WP1."""
    clock = SimClock()
    observer = SkipCatcher()
    loop = ControlLoop(
        ScriptedDriver(clock, _stuck_at_start), create_mission_tree(PatienceModel()), clock, ROUTE,
        seed=3, observers=[observer], time_limit_s=150.0,
    )  # fmt: skip
    loop.run()
    assert observer.early is not None and observer.at_skip is not None
    return Samples(observer.early, observer.at_skip)


def _text(renderable: RenderableType) -> str:
    console = Console(record=True, width=120, force_terminal=True)
    console.print(renderable)
    return console.export_text()


def _row(state: ViewState, name: str) -> tuple[str, bool]:
    row = next(r for r in state.tree if r.name == name)
    return row.status, row.on_running_branch


def test_the_tree_shows_each_node_with_its_status_and_feedback(samples: Samples) -> None:
    text = _text(render_tree(samples.early))
    assert "Mission RUNNING" in text
    assert "ObstacleAhead FAILURE" in text
    assert "GoToWaypoint RUNNING" in text
    assert "PatienceTimeout RUNNING  waiting" in text
    assert "ChooseShortcut INVALID" in text


def test_a_child_cancelled_in_the_same_tick_shows_what_it_did(samples: Samples) -> None:
    state = samples.at_skip
    assert _row(state, "PatienceTimeout") == ("FAILURE", False)
    assert _row(state, "GoToWaypoint") == ("RUNNING", True)
    assert _row(state, "ChooseShortcut") == ("SUCCESS", False)
    assert "GoToWaypoint RUNNING" in _text(render_tree(state))


def test_the_telemetry_shows_target_patience_and_counters(samples: Samples) -> None:
    state = samples.early
    assert state.telemetry.p_wait is not None
    text = _text(render_telemetry(state))
    for expected in ("telemetry", "WP1  30.0 m", "bearing   0° vs heading 0°", "p(wait|t) 1.000",
                     "last draw t=5 s", "0 reached, 0 skipped", "speed 10x", "E 0.0 m, N 0.0 m"):  # fmt: skip
        assert expected in text


def test_after_a_skip_the_shortcut_target_is_exempt_and_the_skip_is_counted(samples: Samples) -> None:
    state = samples.at_skip
    assert state.telemetry.skips == 1 and state.telemetry.mode == "shortcut"
    assert state.telemetry.p_wait is None
    assert "p(wait|t) exempt" in _text(render_telemetry(state))


def test_the_map_numbers_waypoints_and_marks_the_robot(samples: Samples) -> None:
    text = _text(render_map(samples.at_skip, width=20, height=10))
    lines = text.splitlines()
    assert len(lines) == 10 and max(len(line) for line in lines) <= 20
    assert lines[0].strip() == "3" and lines[-1].strip() == "@"
    assert "1" in text and "2" in text and "-" in text


def test_the_whole_view_has_tree_telemetry_and_map(samples: Samples) -> None:
    text = _text(render_view(samples.early, ["    1.0 s  mission_start"]))
    for title in ("tree", "telemetry", "map", "events", "mission_start"):
        assert title in text


def test_a_view_state_survives_json(samples: Samples) -> None:
    state = samples.at_skip
    assert ViewState.from_dict(json.loads(json.dumps(state.to_dict()))) == state


def test_an_event_is_one_plain_line() -> None:
    line = render_event_line(Event(12.04, "skip", {"waypoint": 0, "survival": 0.538691, "u": 0.9}))
    assert line == "    12.0 s  skip             WP1 survival=0.5387 u=0.9"


def test_labels_of_crowded_waypoints_stay_whole_and_apart(samples: Samples) -> None:
    base = samples.early
    far = (ORIGIN[0] + 1e-3, ORIGIN[1] + 1e-3)
    crowded = tuple(WaypointView(f"WP{i + 1}", *(far if i == 10 else ORIGIN), "pending") for i in range(12))
    state = dataclasses.replace(
        base, waypoints=crowded, track=(ORIGIN,)
    )  # ten labels and the robot on a cell
    text = _text(render_map(state, width=30, height=8))
    for number in range(1, 13):
        assert len(re.findall(rf"(?<!\d){number}(?!\d)", text)) == 1, number
    assert text.count("@") == 1


def test_the_legend_names_the_waypoints_and_every_colour(samples: Samples) -> None:
    text = _text(render_legend(samples.early, width=40))
    assert "1…3 WP1…WP3" in text
    for meaning in ("green reached", "red skipped", "dim passed", "inverse target"):
        assert meaning in text
    assert max(len(line) for line in text.splitlines()) <= 40


def test_patience_draws_and_commands_fold_into_one_updating_line_each() -> None:
    feed = EventFeed()
    for t_s in (1.0, 2.0, 3.0):
        feed.add(Event(t_s, "patience_draw", {"waypoint": 0, "u": t_s / 10}), ("WP1", "WP2"))
    feed.add(Event(3.5, "arrival", {"waypoint": 0}), ("WP1", "WP2"))
    feed.add(Event(4.0, "command", {"throttle_us": 1600}))
    feed.add(Event(5.0, "command", {"throttle_us": 1700}))
    assert feed.lines == (
        "   3.0 s patience_draw WP1 u=0.3",
        "   3.5 s arrival WP1",
        "   5.0 s command throttle_us=1700",
    )


def test_waypoint_fields_show_the_logged_name_or_the_route_name() -> None:
    from_file = Event(
        9.0, "shortcut", {"skipped": 3, "skipped_name": "WP3", "target": 5, "target_name": "WP5"}
    )
    in_memory = Event(9.0, "shortcut", {"skipped": 2, "target": 4})
    names = tuple(f"WP{i}" for i in range(1, 7))
    assert render_event_line(from_file) == render_event_line(in_memory, names)
    assert render_event_line(in_memory, names).endswith("shortcut         skipped=WP3 target=WP5")


SPLITS = [(80, True, False), (90, True, False), (100, False, True), (200, False, True)]


@pytest.mark.parametrize(("width", "compact", "telemetry_left"), SPLITS)
def test_the_split_follows_the_console_width(
    samples: Samples, width: int, compact: bool, telemetry_left: bool
) -> None:
    geo = view_geometry(samples.early, width, 30)  # a route due north: a narrow map leaves the tree room
    assert (geo.compact, geo.telemetry_left) == (compact, telemetry_left)
    assert geo.map_size[0] == width - geo.tree_width - 4
    console = Console(record=True, width=width, height=30, force_terminal=True)
    console.print(render_view(samples.early, size=(width, 30)))
    assert len(console.export_text().splitlines()) == 30


@pytest.mark.parametrize("size", [(20, 5), (40, 12), (60, 15), (79, 20), (121, 16), (250, 24), (300, 90)])
def test_the_view_never_overflows_the_console(samples: Samples, size: tuple[int, int]) -> None:
    console = Console(record=True, width=size[0], height=size[1], force_terminal=True)
    console.print(render_view(samples.early, ["   1.0 s arrival WP1"] * 40, size, ("status",)))
    lines = console.export_text().splitlines()
    assert len(lines) <= size[1] and max(len(line) for line in lines) <= size[0]

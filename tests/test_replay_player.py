"""Replay playback: pause, single steps, seeking, the end state with its summary, and the terminal's keys."""

from __future__ import annotations

import io
import json
import math
import os
import termios
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest
import typer
from rich.console import Console
from typer.testing import CliRunner

from bt_nav.blackboard.events import Event
from bt_nav.blackboard.sensors import GpsFix, Heading, SensorSnapshot
from bt_nav.cli.view_commands import register
from bt_nav.clock import Clock, SimClock
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop, StepRecord
from bt_nav.testing import ScriptedDriver
from bt_nav.tree import create_mission_tree
from bt_nav.view.keys import BACK, FORWARD, PAUSE, QUIT, NoKeys, parse_keys, terminal_keys
from bt_nav.view.live import ViewRecorder
from bt_nav.view.player import Frame, ReplayPlayer, build_frames, start_index
from bt_nav.view.replay import read_log, replay
from tests.geometry import line_route

ROUTE = line_route(3, spacing_m=40.0)


class ScriptedKeys:
    """Keys pressed at given times of a `SimClock`; each read moves the clock on."""

    def __init__(self, clock: Clock, presses: Sequence[tuple[float, str]]) -> None:
        self.clock = clock
        self._presses = list(presses)

    def read(self, timeout_s: float | None) -> str | None:
        deadline = None if timeout_s is None else self.clock.now() + timeout_s
        if self._presses and (deadline is None or self._presses[0][0] <= deadline):
            at_s, command = self._presses.pop(0)
            self.clock.sleep_until(at_s)
            return command
        if deadline is None:
            return QUIT
        self.clock.sleep_until(deadline)
        return None


class JsonlLog:
    """Events and view states as the run logger writes them (views first)."""

    def __init__(self) -> None:
        self.lines: list[dict[str, Any]] = []
        self.views = ViewRecorder(
            lambda t_s, state: self.lines.append({"t_s": t_s, "event": "view", "state": state})
        )

    def on_event(self, event: Event) -> None:
        self.views.on_event(event)
        self.lines.append(event.as_dict())

    def on_step(self, step: StepRecord) -> None:
        self.views.on_step(step)


def _hopping(now: float) -> SensorSnapshot:
    """A robot that is at WP1 from 2 s, WP2 from 4 s and WP3 from 6 s."""
    spot = ROUTE[min(max(int(now // 2) - 1, 0), 2)] if now >= 2.0 else None
    gps = None if spot is None else GpsFix(spot.lat_deg, spot.lon_deg, 1.0, now)
    return SensorSnapshot(now, gps=gps, heading=Heading(0.0, 0.0, now))


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """events.jsonl of a mission completed at 6 s."""
    writer, clock = JsonlLog(), SimClock()
    result = ControlLoop(ScriptedDriver(clock, _hopping), create_mission_tree(PatienceModel()), clock, ROUTE,
                         observers=[writer], time_limit_s=60.0).run()  # fmt: skip
    assert result.complete
    path = tmp_path_factory.mktemp("run") / "events.jsonl"
    path.write_text("".join(json.dumps(line) + "\n" for line in writer.lines), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def frames(log: Path) -> list[Frame]:
    """The log's frames."""
    return build_frames([(entry.event, entry.state) for entry in read_log(log)])


def _play(frames: list[Frame], presses: Sequence[tuple[float, str]], speed: float = 1.0,
          start: int = 0) -> list[tuple[float, float, str]]:  # fmt: skip
    """(wall time, frame time, status) of every redraw."""
    wall, shown = SimClock(), []

    def show(frame: Frame, status: str) -> None:
        shown.append((wall.now(), frame.t_s, status))

    ReplayPlayer(frames, speed, ScriptedKeys(wall, presses), wall, show, start).run()
    return shown


def _changes(shown: list[tuple[float, float, str]]) -> list[tuple[float, float]]:
    """(wall, frame time) where the frame shown changed."""
    out = [shown[0][:2]]
    for wall_s, t_s, _ in shown[1:]:
        if t_s != out[-1][1]:
            out.append((wall_s, t_s))
    return [(round(w, 1), round(t, 1)) for w, t in out]


def test_the_log_ends_on_the_completed_state_and_its_summary(frames: list[Frame]) -> None:
    last = frames[-1]
    assert last.end is not None and last.end.fields["reason"] == "complete"
    assert last.state.telemetry.arrivals == 3
    assert {row.name: row.status for row in last.state.tree}["MissionComplete"] == "SUCCESS"
    assert last.footer() == ("mission complete after 6.1 s: reached 3 of 3, skipped 0; driven 0 m, 0 J",)
    assert any(" arrival WP3" in line for line in last.events)
    assert not any(" arrival WP3" in line for line in frames[-3].events)  # events in step with the clock


def test_playback_follows_the_clock_to_the_end(frames: list[Frame]) -> None:
    changes = _changes(_play(frames, []))
    assert [t for _, t in changes] == [round(f.t_s, 1) for f in frames][: len(changes)]
    assert changes[-1][1] == round(frames[-1].t_s, 1)
    assert all(abs((w - changes[0][0]) - (t - changes[0][1])) < 0.15 for w, t in changes)


def test_space_pauses_arrows_step_and_space_resumes(frames: list[Frame]) -> None:
    shown = _play(frames, [(0.5, PAUSE), (3.0, FORWARD), (3.1, FORWARD), (3.2, BACK), (4.0, PAUSE)])
    t = [round(f.t_s, 1) for f in frames]
    changes = _changes(shown)
    assert changes[:4] == [(0.0, t[0]), (3.0, t[1]), (3.1, t[2]), (3.2, t[1])]
    assert changes[4] == (5.0, t[2])  # resumed at 4.0 from t[1]: the next state is due a second later
    assert "paused" in next(status for wall_s, _, status in shown if wall_s == 3.0)
    assert changes[-1][1] == t[-1]


def test_the_status_line_offers_what_space_does_now(frames: list[Frame]) -> None:
    shown = _play(frames, [(0.5, PAUSE), (1.0, PAUSE)])
    paused = [status for _, _, status in shown if "paused" in status]
    playing = [status for _, _, status in shown if "playing" in status]
    assert paused and all("space play " in status and "pause " not in status for status in paused)
    assert playing and all("space pause" in status for status in playing)


def test_q_quits_where_it_is(frames: list[Frame]) -> None:
    shown = _play(frames, [(1.5, QUIT)])
    assert shown[-1][1] == pytest.approx(frames[1].t_s)


def test_from_starts_at_the_last_state_before_the_time(frames: list[Frame]) -> None:
    assert start_index(frames, None) == 0
    assert frames[start_index(frames, 3.0)].t_s == pytest.approx(2.1)
    assert _play(frames, [], speed=math.inf, start=start_index(frames, 3.0))[0][1] == pytest.approx(2.1)


def test_replay_on_a_terminal_from_a_time_ends_on_the_summary(log: Path) -> None:
    console = Console(file=io.StringIO(), record=True, width=100, height=30, force_terminal=True)
    last = replay(log, math.inf, console, from_s=3.0)
    text = console.export_text()
    assert last is not None and last.end is not None
    assert "MissionComplete SUCCESS" in text and "mission complete after 6.1 s: reached 3 of 3" in text
    assert "replay playing max" in text and "space pause" in text


def test_replay_off_a_terminal_from_a_time_prints_only_later_events(log: Path) -> None:
    out = io.StringIO()
    replay(log, math.inf, Console(file=out, width=120), from_s=3.0)
    lines = out.getvalue().splitlines()
    assert all(float(line.split()[0]) >= 3.0 for line in lines[:-1])
    assert [line.split()[2:4] for line in lines if " arrival " in line] == [
        ["arrival", "WP2"],
        ["arrival", "WP3"],
    ]
    assert lines[-1].startswith("mission complete after 6.1 s")


def test_terminal_key_sequences_are_commands() -> None:
    assert parse_keys(b" \x1b[C\x1b[Dqx\x1bOC") == [PAUSE, FORWARD, BACK, QUIT, FORWARD]


def test_without_a_terminal_there_are_no_keys_and_a_pause_cannot_hang() -> None:
    clock = SimClock()
    with terminal_keys(clock, io.StringIO()) as keys:
        assert isinstance(keys, NoKeys)
        assert keys.read(0.5) is None and clock.now() == 0.5
        assert keys.read(None) == QUIT


def test_a_terminal_is_put_in_cbreak_mode_and_restored_even_after_an_error() -> None:
    leader, follower = os.openpty()
    try:
        with os.fdopen(follower, "r", closefd=False) as stream:
            before = termios.tcgetattr(follower)
            with pytest.raises(RuntimeError), terminal_keys(SimClock(), stream) as keys:
                assert not termios.tcgetattr(follower)[3] & termios.ICANON
                os.write(leader, b"\x1b[C")
                assert keys.read(1.0) == FORWARD
                raise RuntimeError("boom")
            assert termios.tcgetattr(follower) == before
    finally:
        os.close(leader)
        os.close(follower)


def test_the_replay_command_seeks_and_ends_on_the_summary(log: Path) -> None:
    app = typer.Typer()
    register(app)
    result = CliRunner().invoke(app, ["replay", str(log.parent), "--speed", "max", "--from", "4"])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert all(float(line.split()[0]) >= 4.0 for line in lines[:-1])
    assert lines[-1] == "mission complete after 6.1 s: reached 3 of 3, skipped 0; driven 0 m, 0 J"

"""The live view at 80x24, 100x30 and 200x50: nothing the legend names is cut; docs/live_view.md shows it.

The run is the README's, `bt-nav run trees/encinitas_low.yaml --seed 25`, drawn in the tick patience for
WP3 ran out (91.1 s). Set BT_NAV_WRITE_CAPTURES=1 to rewrite the captures in docs/live_view.md and
README.md from this run.
"""

from __future__ import annotations

import io
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from rich.console import Console

from bt_nav.blackboard.events import Event
from bt_nav.missions.loader import load_mission
from bt_nav.runner import StepRecord
from bt_nav.settings import RunSettings
from bt_nav.trial import plan_trial, run_trial
from bt_nav.view.live import LiveView
from bt_nav.view.render import STATUS_GLYPHS
from bt_nav.view.state import ViewSampler

SIZES = ((80, 24), (100, 30), (200, 50))
SEED = 25
DOC = Path(__file__).parent.parent / "docs" / "live_view.md"
ROOT = Path(__file__).parent.parent
README = ROOT / "README.md"


@dataclass
class Captures:
    """Text of the live view at each size, in the tick patience ran out and at the run's end."""

    mid: dict[tuple[int, int], str] = field(default_factory=dict)
    end: dict[tuple[int, int], str] = field(default_factory=dict)
    tree: list[tuple[str, str]] = field(default_factory=list)


def _text(view: LiveView, size: tuple[int, int]) -> str:
    console = Console(file=io.StringIO(), record=True, width=size[0], height=size[1], force_terminal=True)
    console.print(view.frame())
    return console.export_text()


class MidMission:
    """Captures every view once, at the step in which patience ran out (the first skip)."""

    def __init__(self, views: dict[tuple[int, int], LiveView], captures: Captures) -> None:
        self.views, self.captures = views, captures
        self.sampler = ViewSampler(speedup=None)
        self.last: StepRecord | None = None
        self.skipped = False

    def on_event(self, event: Event) -> None:
        """Note the skip."""
        self.skipped = self.skipped or event.name == "skip"

    def on_step(self, step: StepRecord) -> None:
        self.sampler.observe(step)
        self.last = step
        if self.skipped and not self.captures.mid:
            self.captures.mid = {size: _text(view, size) for size, view in self.views.items()}


@pytest.fixture(scope="module")
def captures() -> Captures:
    """The shipped Encinitas low-serotonin mission, seed 25, drawn at every size."""
    plan = plan_trial(load_mission(ROOT / "trees" / "encinitas_low.yaml"), RunSettings(seed=SEED))
    views = {size: LiveView(Console(file=io.StringIO(), width=size[0], height=size[1], force_terminal=True),
                            speedup=None) for size in SIZES}  # fmt: skip
    result = Captures()
    mid = MidMission(views, result)
    run_trial(plan, (*views.values(), mid))
    result.end = {size: _text(view, size) for size, view in views.items()}
    assert mid.last is not None
    result.tree = [(row.name, row.status) for row in mid.sampler.sample(mid.last).tree]
    return result


def panel_body(text: str, title: str) -> list[str]:
    """The lines inside the panel titled `title` (between its side borders)."""
    lines = text.splitlines()
    for top, line in enumerate(lines):
        match = re.search(rf"╭─+ {re.escape(title)} ─+╮", line)
        if match:
            left, right = match.start(), match.end() - 1
            body = []
            for below in lines[top + 1 :]:
                if below[left] == "╰":
                    return body
                body.append(below[left + 1 : right])
    raise AssertionError(f"no panel {title!r} in\n{text}")


def _check_fits(text: str, size: tuple[int, int]) -> None:
    lines = text.splitlines()
    assert len(lines) == size[1] and max(len(line) for line in lines) <= size[0]
    assert "(#" not in text


def _check_tree(text: str, tree: list[tuple[str, str]]) -> None:
    body = "\n".join(panel_body(text, "tree"))
    for name, _ in tree:
        assert re.search(rf"[{''.join(STATUS_GLYPHS.values())}] {name} [A-Z]+\b", body), name


def _check_telemetry_whole(text: str) -> None:
    """No telemetry row is cut: no ellipsis, and a blank cell left before the panel's padding."""
    for line in panel_body(text, "telemetry"):
        assert "…" not in line and line[-2:] == "  ", line


def _check_map(text: str, waypoints: int) -> None:
    body = "\n".join(panel_body(text, "map"))
    for number in range(1, waypoints + 1):
        assert len(re.findall(rf"(?<!\d){number}(?!\d)", body)) == 1, f"label {number}"
    assert body.count("@") == 1
    assert f"1…{waypoints} WP1…WP{waypoints}" in text
    for meaning in ("- route", ". track", "@ robot", "green reached", "red skipped", "inverse target"):
        assert meaning in text


@pytest.mark.parametrize("size", SIZES, ids=lambda size: f"{size[0]}x{size[1]}")
def test_mid_mission_nothing_the_legend_names_is_cut(captures: Captures, size: tuple[int, int]) -> None:
    text = captures.mid[size]
    _check_fits(text, size)
    _check_tree(text, captures.tree)
    _check_map(text, 10)
    events = panel_body(text, "events")
    assert sum("patience_draw" in line for line in events) <= 1
    _check_telemetry_whole(text)


@pytest.mark.parametrize("size", SIZES, ids=lambda size: f"{size[0]}x{size[1]}")
def test_the_final_frame_shows_the_outcome(captures: Captures, size: tuple[int, int]) -> None:
    text = captures.end[size]
    _check_fits(text, size)
    _check_tree(text, captures.tree)
    assert "Mission SUCCESS" in text and "MissionComplete SUCCESS" in text and "Stop SUCCESS" in text
    _check_telemetry_whole(text)
    assert "4 reached, 1 skipped of 10" in text


def _doc_blocks(path: Path) -> dict[str, str]:
    doc = path.read_text(encoding="utf-8")
    return dict(re.findall(r"<!-- capture (\S+) -->\n```text\n(.*?)```", doc, flags=re.S))


def _write_blocks(path: Path, blocks: dict[str, str]) -> None:
    doc = path.read_text(encoding="utf-8")
    for key, text in blocks.items():
        head = f"<!-- capture {key} -->\n```text\n"
        doc = re.sub(
            rf"{re.escape(head)}.*?```", (head + text + "```").replace("\\", "\\\\"), doc, flags=re.S
        )
    path.write_text(doc, encoding="utf-8")


def test_the_docs_show_the_view_at_every_size(captures: Captures) -> None:
    if os.environ.get("BT_NAV_WRITE_CAPTURES"):
        _write_blocks(DOC, {f"{w}x{h}": text for (w, h), text in captures.mid.items()})
        _write_blocks(README, {"100x30": captures.mid[(100, 30)]})
    blocks = _doc_blocks(DOC)
    for size in SIZES:
        text = blocks[f"{size[0]}x{size[1]}"]
        _check_fits(text, size)
        _check_map(text, 10)
    assert _doc_blocks(README) == {"100x30": blocks["100x30"]}

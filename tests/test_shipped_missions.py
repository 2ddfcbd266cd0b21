"""Every shipped mission validates and drives a short simulated mission."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bt_nav.missions.loader import load_mission
from bt_nav.settings import resolve_settings
from bt_nav.trial import plan_trial, run_trial

ROOT = Path(__file__).parents[1]
TREES = sorted((ROOT / "trees").glob("*.yaml"))


@pytest.mark.parametrize("path", TREES, ids=[p.stem for p in TREES])
def test_shipped_mission_runs_in_the_simulator(
    path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # the learning mission keeps its weights under the working folder
    plan = plan_trial(load_mission(path), resolve_settings(seed=5, time_limit_s=90.0))
    result = run_trial(plan)
    assert result.reason in ("complete", "time_limit")
    assert result.records[0].outcome.value == "reached"  # every route starts a few metres before WP1
    assert sum(r.distance_m for r in result.records) > 20.0
    names = {event.name for event in result.events}
    assert {"mission_start", "arrival", "patience_draw", "mission_end"} <= names


def test_make_demo_shows_a_skip_and_a_shortcut_in_its_first_minutes() -> None:
    demo = re.search(r"bt-nav run (\S+) --seed (\d+)", (ROOT / "Makefile").read_text())
    assert demo is not None
    plan = plan_trial(load_mission(ROOT / demo[1]), resolve_settings(seed=int(demo[2]), time_limit_s=180.0))
    events = {event.name: event for event in reversed(run_trial(plan).events)}  # the first of each name
    assert "skip" in events and "shortcut" in events
    assert events["skip"].t_s < 180.0

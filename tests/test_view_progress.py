"""The progress bar of runs without the live view."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from bt_nav.clock import SimClock
from bt_nav.drivers.sim import SimDriver
from bt_nav.missions.loader import load_mission
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop
from bt_nav.settings import RunSettings
from bt_nav.sim.world import load_world
from bt_nav.tree import create_mission_tree
from bt_nav.trial import plan_trial, run_trial
from bt_nav.view.progress import MissionProgress

ROOT = Path(__file__).parents[1]


def test_progress_counts_settled_waypoints_and_shows_sim_time() -> None:
    route_name = "encinitas_community_park"
    route = load_world("encinitas").routes[route_name][:3]
    console = Console(record=True, width=100, force_terminal=True)
    clock = SimClock()
    progress = MissionProgress(console, len(route))
    with progress:
        result = ControlLoop(SimDriver.for_world("encinitas", route_name, seed=4, clock=clock),
                             create_mission_tree(PatienceModel.for_serotonin("high")), clock, route, seed=4,
                             observers=[progress], time_limit_s=600.0).run()  # fmt: skip
    assert result.complete
    text = console.export_text()
    assert "waypoints" in text and "3 reached, 0 skipped of 3" in text
    assert f"sim {result.elapsed_s:.0f} s" in text


def test_after_a_shortcut_the_bar_counts_reached_and_skipped_waypoints_as_the_telemetry_does() -> None:
    plan = plan_trial(load_mission(ROOT / "trees" / "encinitas_low.yaml"), RunSettings(seed=25))
    console = Console(record=True, width=100, force_terminal=True)
    with MissionProgress(console, len(plan.waypoints)) as progress:
        result = run_trial(plan, (progress,))
    assert result.complete  # WP1, WP2, then WP3 skipped for WP9 and WP10: 4 reached, 1 skipped
    final = console.export_text().splitlines()[-1]
    assert "4 reached, 1 skipped of 10" in final and "10/10" not in final

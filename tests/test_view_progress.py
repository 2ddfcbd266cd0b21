"""The progress bar of runs without the live view."""

from __future__ import annotations

from rich.console import Console

from bt_nav.clock import SimClock
from bt_nav.drivers.sim import SimDriver
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop
from bt_nav.sim.world import load_world
from bt_nav.tree import create_mission_tree
from bt_nav.view.progress import MissionProgress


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
    assert "waypoints" in text and "3/3" in text
    assert f"sim {result.elapsed_s:.0f} s" in text

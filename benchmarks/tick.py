"""Cost of ticking the default mission tree, against a bare py_trees tree of as many trivial nodes.

Run: python benchmarks/tick.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import py_trees
from geographiclib.geodesic import Geodesic

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds

from bt_nav.blackboard.mission import Waypoint
from bt_nav.blackboard.sensors import GpsFix, Heading, SensorSnapshot, SonarRanges
from bt_nav.clock import SimClock
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop
from bt_nav.testing import BehaviourHarness, ScriptedDriver
from bt_nav.tree import create_mission_tree

TICKS = 5_000
ORIGIN = (33.0338, -117.2812)


def _route() -> tuple[Waypoint, ...]:
    points = [Geodesic.WGS84.Direct(*ORIGIN, 0.0, 1_000.0 * (i + 1)) for i in range(3)]
    return tuple(Waypoint(p["lat2"], p["lon2"]) for p in points)


def _bare_tree() -> py_trees.trees.BehaviourTree:
    """The default tree's exact shape built from trivial py_trees leaves with the same statuses."""
    b = py_trees.behaviours
    reflex = py_trees.composites.Sequence("reflex", False, [b.Failure("ahead"), b.Running("avoid")])
    finish = py_trees.composites.Sequence("finish", False, [b.Failure("complete"), b.Success("stop")])
    patience = py_trees.decorators.PassThrough("patience", b.Running("drive"))
    reach = py_trees.composites.Sequence("reach", False, [patience, b.Success("advance")])
    navigate = py_trees.composites.Selector("navigate", False, [reach, b.Success("shortcut")])
    return py_trees.trees.BehaviourTree(
        py_trees.composites.Selector("root", False, [reflex, finish, navigate])
    )


def main() -> None:
    """Print µs per tick (default tree vs bare tree, and their ratio) and µs per control-loop step."""
    root = create_mission_tree(PatienceModel.for_serotonin("high"))
    nodes = sum(1 for _ in root.iterate())
    harness = BehaviourHarness(root, route=_route(), period_s=0.1)
    harness.gps(*ORIGIN).heading(0.0).sonar(5.0, 5.0, 5.0)

    def tick_mission() -> None:
        for _ in range(TICKS):
            harness.tree.tick()
            harness.events.drain()

    bare = _bare_tree()

    def tick_bare() -> None:
        for _ in range(TICKS):
            bare.tick()

    mission_s = median_seconds(tick_mission)
    bare_s = median_seconds(tick_bare)
    print(f"default mission tree ({nodes} nodes): {mission_s / TICKS * 1e6:.1f} µs/tick")
    print(f"bare py_trees tree, same shape ({nodes} trivial nodes): {bare_s / TICKS * 1e6:.1f} µs/tick")
    print(f"ratio: {mission_s / bare_s:.2f}x (goal <= 1.5x), medians of 7 runs of {TICKS} ticks")

    def control_loop() -> None:
        py_trees.blackboard.Blackboard.clear()
        clock = SimClock()
        fix = GpsFix(*ORIGIN, 3.0, 0.0)

        def script(now: float) -> SensorSnapshot:
            return SensorSnapshot(
                now,
                GpsFix(fix.lat_deg, fix.lon_deg, 3.0, now),
                Heading(0.0, 0.0, now),
                SonarRanges(5.0, 5.0, 5.0, now),
            )

        loop = ControlLoop(
            ScriptedDriver(clock, script),
            create_mission_tree(PatienceModel()),
            clock,
            _route(),
            rate_hz=10.0,
            time_limit_s=TICKS / 10.0,
        )
        loop.run()

    step_s = median_seconds(control_loop, repeats=5)
    print(f"control-loop step with a scripted driver: {step_s / TICKS * 1e6:.1f} µs/step (median of 5)")


if __name__ == "__main__":
    main()

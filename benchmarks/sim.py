"""Simulator speed: simulated seconds per wall second of missions, and batch robot-steps/s.

Three measurements, each the median of several runs, each with a baseline measured in the same run:

1. The full mission: `SimDriver` + `ControlLoop` + `create_mission_tree` (low serotonin) on the
   Encinitas route ``encinitas_community_park`` at 10 Hz control, one seed per run. Reported as
   simulated seconds per wall second (goal: >= 1,000x real time on one core), beside the same
   tree and loop replaying the first seed's recorded snapshots with no simulator (the baseline:
   the tree's and the loop's own cost, a ceiling on what a faster simulator can give).
2. A mission-length drive of the same route through `SimDriver` at 10 Hz control (`read()` + a
   scripted pursuit controller + `command()`; no tree), beside the same loop's cost with a bare
   `SimClock` (the baseline: controller and loop overhead alone).
3. `BatchSimulation` of 1,000 robots: robot-steps per second (goal: >= 200,000/s), beside a
   baseline loop of the same length doing a comparable pure-numpy update on arrays of 1,000.

Run: ``python benchmarks/sim.py [--runs 5] [--robots 1000] [--steps 400]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import py_trees

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _replay import ReplayDriver, SnapshotRecorder

from bt_nav.blackboard.command import MotorCommand
from bt_nav.blackboard.mission import Waypoint
from bt_nav.blackboard.sensors import SensorSnapshot
from bt_nav.clock import Clock, SimClock
from bt_nav.drivers.sim import SimDriver
from bt_nav.geo import distance_and_bearing, signed_turn_deg
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop
from bt_nav.sim.simulation import BatchSimulation
from bt_nav.sim.world import load_world
from bt_nav.tree import create_mission_tree

ROUTE = "encinitas_community_park"
CONTROL_DT_S = 0.1
MISSION_LIMIT_S = 900.0
ARRIVAL_M = 20.0
OBSTACLE_M = 10 * 0.0254


def pursuit(snapshot: SensorSnapshot, target: Waypoint) -> tuple[MotorCommand, float]:
    """The paper's bang-bang steering with the lab's obstacle rule; returns the command and distance."""
    if snapshot.gps is None or snapshot.heading is None or snapshot.sonar is None:
        return MotorCommand.neutral("wait"), float("inf")
    sonar = snapshot.sonar
    if sonar.centre_m < OBSTACLE_M or sonar.left_m < OBSTACLE_M:
        return MotorCommand(1600, 1600, "avoid"), float("inf")
    if sonar.right_m < OBSTACLE_M:
        return MotorCommand(1600, 1400, "avoid"), float("inf")
    gps = snapshot.gps
    dist, bearing = distance_and_bearing(gps.lat_deg, gps.lon_deg, target.lat_deg, target.lon_deg)
    error = signed_turn_deg(snapshot.heading.true_deg, bearing)
    steering = 1500 if abs(error) < 10.0 else (1575 if error > 0 else 1425)
    return MotorCommand(1700, steering, "pursuit"), dist


def tree_mission(
    seed: int, driver: SimDriver | ReplayDriver | None = None
) -> tuple[float, float, bool, list[SensorSnapshot]]:
    """One full mission with the tree at 10 Hz (on a fresh `SimDriver` unless a driver is given).

    Returns:
        Wall seconds, simulated seconds, whether it completed, and the snapshots the loop read.
    """
    py_trees.blackboard.Blackboard.clear()
    route = load_world("encinitas").routes[ROUTE]
    clock: Clock = SimClock()
    if driver is None:
        driver = SimDriver.for_world("encinitas", route=ROUTE, seed=seed, clock=clock)
    recorder = SnapshotRecorder()
    tree = create_mission_tree(PatienceModel.for_serotonin("low"))
    loop = ControlLoop(
        driver, tree, clock, route, rate_hz=1.0 / CONTROL_DT_S, seed=seed, observers=[recorder],
        time_limit_s=MISSION_LIMIT_S,
    )  # fmt: skip
    start = time.perf_counter()
    result = loop.run()
    return time.perf_counter() - start, result.elapsed_s, result.complete, recorder.snapshots


def drive_mission(seed: int) -> tuple[float, float, int]:
    """One mission drive; returns wall seconds, simulated seconds and waypoints reached."""
    driver = SimDriver.for_world("encinitas", route=ROUTE, seed=seed)
    route = driver.simulation.world.routes[driver.simulation.route_name]
    clock = driver.clock
    assert isinstance(clock, SimClock)
    reached = 0
    driver.setup()
    start = time.perf_counter()
    while reached < len(route) and clock.now() < MISSION_LIMIT_S:
        clock.advance(CONTROL_DT_S)
        snapshot = driver.read()
        command, dist = pursuit(snapshot, route[reached])
        if dist < ARRIVAL_M and snapshot.gps is not None and snapshot.gps.fresh:
            reached += 1
        driver.command(command)
    wall = time.perf_counter() - start
    driver.stop()
    driver.close()
    return wall, clock.now(), reached


def loop_baseline(sim_s: float) -> float:
    """Wall seconds of the same 10 Hz loop with no simulator (clock + controller on a fixed snapshot)."""
    clock = SimClock()
    snapshot = SensorSnapshot(time_s=0.0)
    target = Waypoint(33.0, -117.0)
    start = time.perf_counter()
    while clock.now() < sim_s:
        clock.advance(CONTROL_DT_S)
        pursuit(snapshot, target)
    return time.perf_counter() - start


def batch_run(robots: int, steps: int) -> float:
    """Wall seconds for `steps` physics steps of a batch of `robots` under per-robot commands."""
    world = load_world("encinitas")
    sim = BatchSimulation(world, seeds=range(robots))
    rng = np.random.default_rng(0)
    steering = rng.choice([1400, 1425, 1500, 1575, 1600], size=robots)
    start = time.perf_counter()
    sim.run(steps, 1700, steering)
    return time.perf_counter() - start


def numpy_baseline(robots: int, steps: int) -> float:
    """Wall seconds of a bare unicycle update on arrays of `robots` (the floor for numpy stepping)."""
    east, north, heading = np.zeros(robots), np.zeros(robots), np.zeros(robots)
    start = time.perf_counter()
    for _ in range(steps):
        heading = heading + 0.01
        east = east + 0.05 * np.sin(heading)
        north = north + 0.05 * np.cos(heading)
    return time.perf_counter() - start


def median_of(runs: int, fn: Callable[[], float]) -> float:
    """Median of `runs` calls of `fn`."""
    return statistics.median(fn() for _ in range(runs))


def main() -> None:
    """Run both benchmarks and print a small report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--robots", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=400)
    args = parser.parse_args()

    missions = [tree_mission(seed) for seed in range(args.runs)]
    replays = [tree_mission(0, ReplayDriver(missions[0][3])) for _ in range(args.runs)]
    mission_ratio = statistics.median(sim_s / wall for wall, sim_s, *_ in missions)
    replay_ratio = statistics.median(sim_s / wall for wall, sim_s, *_ in replays)
    print(f"full mission with the tree (Encinitas {ROUTE}, low 5-HT, 10 Hz, {args.runs} seeds):")
    print(f"  simulated s per wall s   median {mission_ratio:10.0f}x  (goal >= 1000x)")
    print(f"  completed                {[done for *_, done, _ in missions]}, sim length median "
          f"{statistics.median(s for _, s, *_ in missions):.0f} s")  # fmt: skip
    print(f"  tree + loop baseline     {replay_ratio:10.0f}x  (seed 0's snapshots replayed, no simulator)")
    print(f"  ratio to the baseline    {mission_ratio / replay_ratio:10.3f}")

    drives = [drive_mission(seed) for seed in range(args.runs)]
    ratios = [sim_s / wall for wall, sim_s, _ in drives]
    sim_s = statistics.median(s for _, s, _ in drives)
    base = median_of(args.runs, lambda: loop_baseline(sim_s))
    print(f"mission drive (Encinitas, 10 Hz, {args.runs} seeds):")
    print(f"  simulated s per wall s   median {statistics.median(ratios):10.0f}x  (goal >= 1000x)")
    print(f"  waypoints reached        {[r for *_, r in drives]}, sim length median {sim_s:.0f} s")
    print(f"  loop-only baseline       {sim_s / base:10.0f}x  (clock + controller, no simulator)")

    batch = median_of(args.runs, lambda: batch_run(args.robots, args.steps))
    floor = median_of(args.runs, lambda: numpy_baseline(args.robots, args.steps))
    rate = args.robots * args.steps / batch
    print(f"BatchSimulation ({args.robots} robots x {args.steps} steps, {args.runs} runs):")
    print(f"  robot-steps per second   median {rate:10.0f}  (goal >= 200000)")
    print(f"  bare numpy unicycle      {args.robots * args.steps / floor:10.0f}  robot-steps/s")
    print(f"  ratio to the bare loop   {floor / batch:10.3f}")


if __name__ == "__main__":
    main()

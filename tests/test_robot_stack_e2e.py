"""End to end: a simulated mission driven through the IOIO driver and the fake board over a real pty."""

from __future__ import annotations

from bt_nav.blackboard.mission import WaypointOutcome
from bt_nav.clock import PacedClock
from bt_nav.drivers.sim import SimDriver
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop
from bt_nav.sim.world import load_world
from bt_nav.testing.sim_rig import SimulatedRobotRig
from bt_nav.tree import create_mission_tree

ROUTE = "encinitas_community_park"


def test_a_mission_completes_through_the_ioio_stack() -> None:
    route = load_world("encinitas").routes[ROUTE][:3]
    clock = PacedClock(speedup=25.0)  # the board's watchdog runs on wall time: keep commands coming
    rig = SimulatedRobotRig(SimDriver.for_world("encinitas", ROUTE, seed=3, clock=clock), clock)
    loop = ControlLoop(rig, create_mission_tree(PatienceModel.for_serotonin("high")), clock, route,
                       rate_hz=10.0, seed=3, time_limit_s=300.0)  # fmt: skip
    result = loop.run()
    assert result.complete
    assert all(r.outcome == WaypointOutcome.REACHED for r in result.records)
    assert rig.board.commanded_us == (1500, 1500)
    assert rig.fake.pulse_us(3) is None  # soft close: the board reset and stopped its pulses
    assert sum(r.distance_m for r in result.records) > 40.0

"""A simulated mission through the IOIO driver and the fake board while the board dies and comes back.

The board is the fake on a pty behind a stable link path (as /dev/rfcomm0 is); `power_off()` is its
process dying (the pty closes, every pulse stops) and `power_on()` a new one on a new pty under the same
path. The loop runs 25 times faster than wall time, so the 2 s grace of the robot is 50 clock seconds.
"""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from bt_nav.blackboard.mission import WaypointOutcome
from bt_nav.cli.errors import ExitCode, exit_code_for
from bt_nav.clock import PacedClock, WallClock
from bt_nav.drivers.ioio import IoioConfig
from bt_nav.drivers.sim import SimDriver
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop, MissionResult, StepRecord
from bt_nav.sim.world import load_world
from bt_nav.testing.fake_ioio import FakeIoioBoard, PwmSample
from bt_nav.testing.sim_rig import SimulatedRobotRig
from bt_nav.tree import create_mission_tree

pytestmark = pytest.mark.filterwarnings("error::pytest.PytestUnhandledThreadExceptionWarning")
"""The board's death must end its reader thread as a lost port, never kill it with an unhandled error."""

ROUTE = "encinitas_community_park"
SPEEDUP = 25.0
GRACE_S = 2.0 * SPEEDUP  # the robot's 2 s, in clock seconds
_wall = WallClock()


class BoardKiller:
    """An observer that kills the board `after_s` clock seconds into the mission, and restarts it later."""

    def __init__(self, fake: FakeIoioBoard, after_s: float, back_after_s: float | None) -> None:
        self.fake, self.after_s, self.back_after_s = fake, after_s, back_after_s
        self.off_wall_s: float | None = None
        self.off_index: int | None = None
        """Where in the fake's PWM log the board died."""
        self.thread: threading.Thread | None = None
        self._start_s: float | None = None

    def on_event(self, event: object) -> None:
        """Not needed."""

    def on_step(self, step: StepRecord) -> None:
        """Start the kill once, from its own thread (the loop must keep running meanwhile)."""
        self._start_s = step.t_s if self._start_s is None else self._start_s
        if self.thread is None and step.t_s - self._start_s >= self.after_s:
            self.thread = threading.Thread(target=self._cycle, daemon=True)
            self.thread.start()

    def _cycle(self) -> None:
        self.off_wall_s, self.off_index = _wall.now(), len(self.fake.pwm_log)
        self.fake.power_off()
        if self.back_after_s is not None:
            threading.Event().wait(self.back_after_s)
            self.fake.power_on()


def _mission(
    tmp_path: Path, back_after_s: float | None
) -> tuple[MissionResult, SimulatedRobotRig, BoardKiller]:
    route = load_world("encinitas").routes[ROUTE][:2]
    clock = PacedClock(speedup=SPEEDUP)
    sim = SimDriver.for_world("encinitas", ROUTE, seed=3, clock=clock)
    config = IoioConfig(url="", reconnect_interval_s=0.05)
    rig = SimulatedRobotRig(sim, clock, config, link_path=tmp_path / "rfcomm0")
    killer = BoardKiller(rig.fake, after_s=10.0, back_after_s=back_after_s)
    tree = create_mission_tree(PatienceModel.for_serotonin("high"))
    loop = ControlLoop(rig, tree, clock, route, rate_hz=10.0, seed=3, time_limit_s=300.0, observers=[killer],
                       link_grace_s=GRACE_S)  # fmt: skip
    result = loop.run()
    if killer.thread is not None:
        killer.thread.join(timeout=10)
    return result, rig, killer


def _drive_pins_after(killer: BoardKiller) -> list[PwmSample]:
    """The throttle and steering samples of the fake's PWM log from the board's death on."""
    assert killer.off_index is not None, "the board was killed"
    return [s for s in killer.fake.pwm_log[killer.off_index :] if s.pin in (3, 4)]


def _names(result: MissionResult) -> list[str]:
    return [event.name for event in result.events]


def test_a_board_that_dies_and_restarts_0_3_s_later_pauses_and_the_mission_completes(tmp_path: Path) -> None:
    result, rig, killer = _mission(tmp_path, back_after_s=0.3)
    assert result.complete and result.reason == "complete", result.error
    assert all(r.outcome == WaypointOutcome.REACHED for r in result.records)
    assert _names(result).count("link_paused") == 1 and _names(result).count("link_resumed") == 1
    assert rig.fake.sessions == 2  # handshaken again with the new board, and set up again
    resumed = next(e for e in result.events if e.name == "link_resumed")
    assert 0.3 * SPEEDUP <= resumed.fields["paused_s"] < GRACE_S
    assert result.paused_s == pytest.approx(resumed.fields["paused_s"], abs=1e-3)
    # the fake's decoded PWM log: off when the board died, neutral from its setup, motion only after
    after = _drive_pins_after(killer)
    first_motion = next(i for i, s in enumerate(after) if s.pulse_us not in (None, 1500.0))
    gap = after[:first_motion]
    assert [s.pulse_us for s in gap[:2]] == [None, None]  # both drive pins stop as the board dies
    assert {s.pulse_us for s in gap[2:]} == {1500.0}  # the new board's setup: neutral until resumed
    assert after[first_motion].t_s - gap[0].t_s >= 0.3


def test_a_board_that_stays_away_5_s_ends_the_mission_link_lost_with_motors_neutral(tmp_path: Path) -> None:
    result, _, killer = _mission(tmp_path, back_after_s=None)
    ended_wall_s = _wall.now()
    assert not result.complete and result.reason == "link_lost"
    assert exit_code_for(result.reason) == ExitCode.LINK_LOST
    assert killer.off_wall_s is not None and ended_wall_s - killer.off_wall_s < 5.0  # the board still away
    assert _names(result)[-3:] == ["link_paused", "link_lost", "mission_end"]
    lost = next(e for e in result.events if e.name == "link_lost")
    assert GRACE_S <= lost.fields["paused_s"] < GRACE_S + 1.0
    paused = next(e for e in result.events if e.name == "link_paused")
    commands = [e for e in result.events if e.name == "command" and e.t_s >= paused.t_s]
    assert all((e.fields["throttle_us"], e.fields["steering_us"]) == (1500, 1500) for e in commands)
    # from the moment the board died, no drive pin carried a pulse at all
    assert [s.pulse_us for s in _drive_pins_after(killer)] == [None, None]

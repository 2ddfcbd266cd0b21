"""Clocks: simulated time moves only when told; wall time only forwards."""

from __future__ import annotations

import pytest

from bt_nav.clock import Clock, PacedClock, SimClock, WallClock
from bt_nav.errors import ConfigError


def test_sim_clock_advances_only_explicitly() -> None:
    clock = SimClock(5.0)
    assert clock.now() == 5.0
    assert clock.advance(0.25) == 5.25
    clock.sleep_until(10.0)
    assert clock.now() == 10.0
    clock.sleep_until(3.0)
    assert clock.now() == 10.0


def test_sim_clock_rejects_going_backwards() -> None:
    with pytest.raises(ConfigError, match="dt_s"):
        SimClock().advance(-1.0)


def test_wall_clock_is_monotonic_and_satisfies_the_protocol() -> None:
    clock = WallClock()
    first = clock.now()
    clock.sleep_until(first + 0.01)
    assert clock.now() >= first + 0.01
    assert isinstance(clock, Clock)
    assert isinstance(SimClock(), Clock)


def test_paced_clock_runs_faster_than_wall_time() -> None:
    clock = PacedClock(speedup=1000.0)
    clock.sleep_until(5.0)
    assert clock.now() == 5.0
    with pytest.raises(ConfigError, match="speedup"):
        PacedClock(0.0)

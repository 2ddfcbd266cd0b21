"""Clocks: the only source of time in bt_nav.

Behaviours and the control loop read time from an injected `Clock`, so the same tree runs against
the wall clock on the robot and a simulated clock in tests and Monte Carlo runs (faster than real time).
This is the only module allowed to read the system's clocks.
"""

from __future__ import annotations

import time
from typing import Protocol, runtime_checkable

from bt_nav.errors import ConfigError


@runtime_checkable
class Clock(Protocol):
    """Anything that tells the time in seconds and can wait for a later time."""

    def now(self) -> float:
        """Return the current time in seconds (monotonic, arbitrary origin)."""
        ...

    def sleep_until(self, t_s: float) -> None:
        """Return once `now()` >= `t_s` (a simulated clock jumps there)."""
        ...


class WallClock:
    """Monotonic wall time since construction, for the real robot."""

    def __init__(self) -> None:
        self._origin = time.monotonic()

    def now(self) -> float:
        """Seconds since this clock was made."""
        return time.monotonic() - self._origin

    def sleep_until(self, t_s: float) -> None:
        """Sleep until the given clock time; returns at once if it has passed."""
        delay = t_s - self.now()
        if delay > 0:
            time.sleep(delay)


class SimClock:
    """Simulated time, advanced explicitly: a 10-minute mission runs in a fraction of a second.

    Args:
        start_s: The initial time in seconds.
    """

    def __init__(self, start_s: float = 0.0) -> None:
        self._now = float(start_s)

    def now(self) -> float:
        """The current simulated time in seconds."""
        return self._now

    def advance(self, dt_s: float) -> float:
        """Move time forward by `dt_s` seconds and return the new time."""
        if not dt_s >= 0.0:
            raise ConfigError(f"Expected `dt_s` to be >= 0, actually: {dt_s}")
        self._now += dt_s
        return self._now

    def sleep_until(self, t_s: float) -> None:
        """Jump to `t_s` (never backwards)."""
        self._now = max(self._now, float(t_s))


class PacedClock:
    """Simulated time that runs at a fixed multiple of wall time (1x, 10x, ...), for watching a sim.

    Args:
        speedup: Simulated seconds per wall second (> 0).
    """

    def __init__(self, speedup: float) -> None:
        if not speedup > 0.0:
            raise ConfigError(f"Expected `speedup` to be > 0, actually: {speedup}")
        self._speedup = speedup
        self._wall = WallClock()
        self._now = 0.0

    @property
    def speedup(self) -> float:
        """Simulated seconds per wall second."""
        return self._speedup

    def now(self) -> float:
        """The current simulated time in seconds."""
        return self._now

    def sleep_until(self, t_s: float) -> None:
        """Wait in wall time until simulated time `t_s` is due, then jump there."""
        self._wall.sleep_until(t_s / self._speedup)
        self._now = max(self._now, float(t_s))

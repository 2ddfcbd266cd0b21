"""Polling with a deadline, for tests of threads, links and devices (never a fixed sleep)."""

from __future__ import annotations

import threading
from collections.abc import Callable

from bt_nav.clock import WallClock

_clock = WallClock()


def wait_for(predicate: Callable[[], object], timeout_s: float = 2.0, interval_s: float = 0.005) -> bool:
    """Poll `predicate` until it is truthy or `timeout_s` of wall time passes; True if it became truthy."""
    deadline = _clock.now() + timeout_s
    pause = threading.Event()
    while _clock.now() < deadline:
        if predicate():
            return True
        pause.wait(interval_s)
    return bool(predicate())

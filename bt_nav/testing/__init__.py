"""Helpers for unit-testing behaviours and trees: a fake clock, a scripted driver, tick loops.

```
harness = BehaviourHarness(GoToWaypoint(), route=[Waypoint(33.0, -117.0)])
harness.gps(33.0, -117.0001).heading(90.0)
assert harness.tick() == Status.SUCCESS
```
"""

from bt_nav.clock import SimClock
from bt_nav.testing.harness import BehaviourHarness, clear_blackboard, expect_statuses, tick_until
from bt_nav.testing.scripted_driver import ScriptedDriver

FakeClock = SimClock
"""A clock that moves only when told (`advance`), for tests."""

__all__ = [
    "BehaviourHarness",
    "FakeClock",
    "ScriptedDriver",
    "clear_blackboard",
    "expect_statuses",
    "tick_until",
]

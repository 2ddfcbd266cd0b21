"""Timeout: fail a child that runs too long, timed by the injected clock (docs/design.md#time).

`py_trees.decorators.Timeout` reads the wall clock, so it would misfire on a simulated clock that runs
a mission in a fraction of a second. This decorator takes the clock from `setup(clock=...)` instead.
"""

from __future__ import annotations

from typing import Any

import py_trees
from py_trees.common import Status
from pydantic import Field

from bt_nav.behaviours.base import take_clock
from bt_nav.behaviours.config import BehaviourConfig, PositiveSeconds, configure
from bt_nav.clock import Clock
from bt_nav.errors import ConfigError


class TimeoutConfig(BehaviourConfig):
    """Parameters of `Timeout` (YAML node `timeout`)."""

    duration_s: PositiveSeconds = Field(description="Clock seconds the child may run.")


class Timeout(py_trees.decorators.Decorator):
    """Pass the child's status through, or stop the child and FAIL once it has run for `duration_s`.

    The deadline is set when the decorator starts (leaves a non-RUNNING status). On the first tick at or
    after the deadline with the child still RUNNING, the child is stopped (INVALID) and the decorator
    returns FAILURE. A child that finishes in time passes its status through.

    Args:
        child: The behaviour or subtree to time.
        config: The parameters (`TimeoutConfig`: `duration_s`, clock seconds the child may stay RUNNING).
        name: Node name.
        **overrides: Fields of `TimeoutConfig` given as keywords (`duration_s=5.0`), checked by the model.

    Raises:
        ConfigError: `duration_s` is missing or not positive.
    """

    def __init__(
        self,
        child: py_trees.behaviour.Behaviour,
        config: TimeoutConfig | None = None,
        name: str = "Timeout",
        **overrides: Any,
    ) -> None:
        super().__init__(name=name, child=child)
        self.config = configure(TimeoutConfig, config, overrides, name)
        self.clock: Clock | None = None
        self.deadline_s = float("inf")
        self.feedback_message = "not yet ticked"

    def setup(self, **kwargs: Any) -> None:
        """Take the clock from the tree's setup arguments."""
        self.clock = take_clock(self, kwargs)

    def initialise(self) -> None:
        """Start the countdown."""
        self.deadline_s = self._now() + self.config.duration_s

    def update(self) -> Status:
        """FAILURE once the deadline has passed with the child still RUNNING, else the child's status."""
        remaining_s = self.deadline_s - self._now()
        if self.decorated.status != Status.RUNNING:
            self.feedback_message = f"child finished with {remaining_s:.1f} s to spare"
            return self.decorated.status
        if remaining_s <= 0.0:
            self.decorated.stop(Status.INVALID)
            self.feedback_message = f"timed out after {self.config.duration_s:g} s"
            return Status.FAILURE
        self.feedback_message = f"{remaining_s:.1f} s left"
        return Status.RUNNING

    def _now(self) -> float:
        if self.clock is None:
            raise ConfigError(f"behaviour '{self.name}' was ticked before setup(clock=...)")
        return self.clock.now()

"""ChooseShortcut: after giving up, head for a uniformly drawn later waypoint.

The rule is docs/design.md#mission-rules.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from py_trees.common import Status

from bt_nav.behaviours.base import NavBehaviour, take_streams
from bt_nav.blackboard import keys
from bt_nav.blackboard.mission import MissionState


class ChooseShortcut(NavBehaviour):
    """Skip the current target for a later waypoint drawn uniformly (the final one included).

    The new target is marked as a shortcut target, so patience does not apply to it; the target clock
    restarts. The skip's reason is `patience` when patience gave up on the target, else `failure` (the
    behaviour driving to it failed). SUCCESS once the new target is set; FAILURE when no later waypoint
    exists.

    Args:
        name: Node name.
    """

    def __init__(self, name: str = "ChooseShortcut") -> None:
        super().__init__(name)
        self.rng: np.random.Generator | None = None
        self.writes(keys.MISSION)
        self.emits()

    def setup(self, **kwargs: Any) -> None:
        """Take the clock and this node's random stream from the tree's setup arguments."""
        super().setup(**kwargs)
        self.rng = take_streams(self, kwargs).generator(f"shortcut/{self.name}")

    def update(self) -> Status:
        """Draw the shortcut target and record the skip."""
        assert self.rng is not None, "setup() gives the random stream"
        mission: MissionState = self.board.get(keys.MISSION)
        later = len(mission.route) - mission.target_index - 1
        if mission.complete or later < 1:
            self.feedback_message = "no later waypoint to take a shortcut to"
            return Status.FAILURE
        skipped = mission.target_index
        new_target = skipped + 1 + int(self.rng.integers(later))
        record = mission.mark_skipped(self.now(), new_target)
        self.board.set(keys.MISSION, mission)  # recorded in py_trees' activity stream as this node's write
        reason = record.skip_reason
        assert reason is not None, "a skipped record has its reason"
        timing = {} if record.skip_time_s is None else {"skip_time_s": record.skip_time_s}
        self.emit("shortcut", skipped=skipped, target=new_target, reason=reason.value, **timing)
        self.feedback_message = (
            f"shortcut from {mission.route[skipped].name} to {mission.route[new_target].name}"
        )
        return Status.SUCCESS

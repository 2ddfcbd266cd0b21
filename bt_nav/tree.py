"""The default mission tree (DESIGN.md §1, §3): obstacle reflex > mission complete > patient navigation.

```
Mission (selector, reactive)
├── ObstacleReflex (sequence, reactive): ObstacleAhead -> AvoidObstacle
├── Finish (sequence, reactive): MissionComplete -> Stop
└── Navigate (selector, reactive)
    ├── ReachTarget (sequence, reactive): PatienceTimeout(drive) -> AdvanceWaypoint
    └── ChooseShortcut
```
`drive` is the subtree that drives to the target: `GoToWaypoint` by default; road following puts a
selector of `FollowSidewalk` and `GoToWaypoint` there.
"""

from __future__ import annotations

import py_trees

from bt_nav.behaviours import (
    AdvanceWaypoint,
    AvoidObstacle,
    ChooseShortcut,
    GoToWaypoint,
    MissionComplete,
    ObstacleAhead,
    PatienceTimeout,
    Stop,
)
from bt_nav.behaviours.avoid_obstacle import TEN_INCHES_M
from bt_nav.patience import PatienceModel

Behaviour = py_trees.behaviour.Behaviour


def create_mission_tree(
    patience: PatienceModel,
    drive: Behaviour | None = None,
    obstacle_threshold_m: float = TEN_INCHES_M,
) -> Behaviour:
    """Build the paper's mission tree.

    Args:
        patience: The patience model (serotonin level) governing targets.
        drive: The subtree that drives to the current target (default: `GoToWaypoint()`).
        obstacle_threshold_m: Sonar range that triggers the obstacle reflex, in metres.

    Returns:
        The root behaviour.
    """
    reflex = py_trees.composites.Sequence(
        "ObstacleReflex",
        memory=False,
        children=[
            ObstacleAhead(threshold_m=obstacle_threshold_m),
            AvoidObstacle(threshold_m=obstacle_threshold_m),
        ],
    )
    finish = py_trees.composites.Sequence("Finish", memory=False, children=[MissionComplete(), Stop()])
    reach = py_trees.composites.Sequence(
        "ReachTarget",
        memory=False,
        children=[PatienceTimeout(drive or GoToWaypoint(), patience), AdvanceWaypoint()],
    )
    navigate = py_trees.composites.Selector("Navigate", memory=False, children=[reach, ChooseShortcut()])
    return py_trees.composites.Selector("Mission", memory=False, children=[reflex, finish, navigate])

"""The default mission tree: obstacle reflex > mission complete > patient navigation.

The rules it implements: docs/design.md#mission-rules.

```
Mission (selector, reactive)
├── ObstacleReflex (sequence, reactive): ObstacleAhead -> AvoidObstacle
├── Finish (sequence, reactive): MissionComplete -> Stop
└── Navigate (selector, reactive)
    ├── ReachTarget (sequence, reactive): PatienceTimeout(drive) -> AdvanceWaypoint
    └── ChooseShortcut
```
`drive` is the subtree that drives to the target: `GoToWaypoint` by default; road following
(`create_road_following_tree`) puts a selector of the `FollowSidewalk` subtree
(`create_follow_sidewalk`) and `GoToWaypoint` there.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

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
from bt_nav.behaviours.config import configure
from bt_nav.behaviours.follow_road import FollowRoad, SearchRoad
from bt_nav.behaviours.follow_sidewalk import FollowSidewalk, FollowSidewalkConfig
from bt_nav.behaviours.road_conditions import OnRoute, RoadInView, TargetPassed
from bt_nav.behaviours.road_state import RoadState
from bt_nav.blackboard.command import PulseMap
from bt_nav.patience import PatienceModel

if TYPE_CHECKING:  # the networks (torch) load at setup, not when a tree is built
    from bt_nav.policies.dqn import DQNAgent
    from bt_nav.policies.segmentation import Segmenter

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


def create_follow_sidewalk(
    config: FollowSidewalkConfig | None = None,
    agent: DQNAgent | None = None,
    segmenter: Segmenter | None = None,
    pulses: PulseMap | None = None,
    name: str = "FollowSidewalk",
    **overrides: Any,
) -> FollowSidewalk:
    """The road-following subtree (see `bt_nav.behaviours.follow_sidewalk`), its nodes sharing one state.

    Args:
        config: The parameters (`FollowSidewalkConfig`).
        agent: The DQN (None: load the config's DQN checkpoint at setup).
        segmenter: RGB frame -> road mask (None: load the config's segmenter checkpoint at setup).
        pulses: The robot's RC pulse map.
        name: The subtree root's name.
        **overrides: Fields of `FollowSidewalkConfig` given as keywords, checked by the same model.

    Returns:
        The subtree's root.

    Raises:
        ConfigError: An override is unknown or out of range.
    """
    road = RoadState(configure(FollowSidewalkConfig, config, overrides, name), agent, segmenter, pulses)
    not_passed = py_trees.decorators.Inverter("NotPassed", TargetPassed(road))
    drive = py_trees.composites.Selector(
        "SearchOrFollow", memory=False, children=[SearchRoad(road), FollowRoad(road)]
    )
    return FollowSidewalk(road, [OnRoute(road), RoadInView(road), not_passed, drive], name)


def create_road_following_tree(
    patience: PatienceModel, follow: FollowSidewalk | None = None, go_to: GoToWaypoint | None = None
) -> Behaviour:
    """The paper's mission tree with road following in the drive slot.

    Args:
        patience: The patience model governing targets.
        follow: The road-following subtree, tried first (default `create_follow_sidewalk()`).
        go_to: The direct GPS-bearing behaviour it falls back to (default `GoToWaypoint()` with the
            same arrival radius as `follow`).

    Returns:
        The root behaviour.
    """
    follow = follow or create_follow_sidewalk()
    shortcut = go_to or GoToWaypoint(arrival_radius_m=follow.config.arrival_radius_m)
    drive = py_trees.composites.Selector("Drive", memory=False, children=[follow, shortcut])
    return create_mission_tree(patience, drive=drive)

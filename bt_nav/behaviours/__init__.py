"""The py_trees behaviours of the paper; one module per behaviour."""

from bt_nav.behaviours import (
    avoid_obstacle,
    choose_shortcut,
    go_to_waypoint,
    mission,
    patience_timeout,
    timeout,
)
from bt_nav.behaviours.avoid_obstacle import AvoidObstacle, ObstacleAhead
from bt_nav.behaviours.choose_shortcut import ChooseShortcut
from bt_nav.behaviours.go_to_waypoint import GoToWaypoint
from bt_nav.behaviours.mission import AdvanceWaypoint, MissionComplete, Stop
from bt_nav.behaviours.patience_timeout import PatienceTimeout
from bt_nav.behaviours.timeout import Timeout

__all__ = [
    "AdvanceWaypoint",
    "AvoidObstacle",
    "ChooseShortcut",
    "GoToWaypoint",
    "MissionComplete",
    "ObstacleAhead",
    "PatienceTimeout",
    "Stop",
    "Timeout",
    "avoid_obstacle",
    "choose_shortcut",
    "go_to_waypoint",
    "mission",
    "patience_timeout",
    "timeout",
]

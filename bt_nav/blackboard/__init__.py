"""Typed blackboard entries and their namespaced keys: what drivers, tree and views share."""

from bt_nav.blackboard import keys, mission, sensors
from bt_nav.blackboard.command import MotorCommand, PulseMap
from bt_nav.blackboard.events import Event, EventLog
from bt_nav.blackboard.mission import MissionState, Waypoint, WaypointOutcome, WaypointRecord
from bt_nav.blackboard.sensors import (
    CameraFrame,
    GpsFix,
    Heading,
    Odometry,
    SensorSnapshot,
    SonarRanges,
)

__all__ = [
    "CameraFrame",
    "Event",
    "EventLog",
    "GpsFix",
    "Heading",
    "MissionState",
    "MotorCommand",
    "Odometry",
    "PulseMap",
    "SensorSnapshot",
    "SonarRanges",
    "Waypoint",
    "WaypointOutcome",
    "WaypointRecord",
    "keys",
    "mission",
    "sensors",
]

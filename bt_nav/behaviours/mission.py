"""Mission bookkeeping leaves: advance on arrival, test for completion, stop the robot."""

from __future__ import annotations

from py_trees.common import Status

from bt_nav.behaviours.base import NavBehaviour
from bt_nav.blackboard import keys
from bt_nav.blackboard.command import MotorCommand
from bt_nav.blackboard.mission import MissionState


class AdvanceWaypoint(NavBehaviour):
    """Record arrival at the current target and move to the next waypoint in route order.

    Runs after a drive behaviour succeeded. Emits `arrival`, and `mission_complete` after the final
    waypoint. SUCCESS; FAILURE when there is no target left.

    Args:
        name: Node name.
    """

    def __init__(self, name: str = "AdvanceWaypoint") -> None:
        super().__init__(name)
        self.writes(keys.MISSION, keys.MOTOR)
        self.emits()

    def update(self) -> Status:
        """Mark the target reached, stop for the moment, and move on."""
        mission: MissionState = self.board.get(keys.MISSION)
        if mission.complete:
            self.feedback_message = "no target left"
            return Status.FAILURE
        reached = mission.target_index
        record = mission.mark_reached(self.now())
        self.board.set(keys.MISSION, mission)  # recorded in py_trees' activity stream as this node's write
        self.board.set(keys.MOTOR, MotorCommand.neutral(self.name))
        self.emit(
            "arrival",
            waypoint=reached,
            time_on_target_s=record.time_on_target_s,
            shortcut_target=record.shortcut_target,
        )
        if mission.complete:
            self.emit("mission_complete", waypoints=len(mission.route))
        self.feedback_message = f"reached {mission.route[reached].name}"
        return Status.SUCCESS


class MissionComplete(NavBehaviour):
    """SUCCESS once the final waypoint has been reached, else FAILURE.

    Args:
        name: Node name.
    """

    def __init__(self, name: str = "MissionComplete") -> None:
        super().__init__(name)
        self.reads(keys.MISSION)

    def update(self) -> Status:
        """Test the mission state; the feedback counts the waypoints as the telemetry does (`Tally`)."""
        mission: MissionState = self.board.get(keys.MISSION)
        self.say("complete: {}" if mission.complete else "{}", mission.tally())
        return Status.SUCCESS if mission.complete else Status.FAILURE


class Stop(NavBehaviour):
    """Command neutral throttle and steering. Always SUCCESS.

    Args:
        name: Node name.
    """

    def __init__(self, name: str = "Stop") -> None:
        super().__init__(name)
        self.writes(keys.MOTOR)

    def update(self) -> Status:
        """Write the neutral command."""
        self.board.set(keys.MOTOR, MotorCommand.neutral(self.name))
        self.feedback_message = "motors neutral"
        return Status.SUCCESS

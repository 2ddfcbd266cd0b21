"""The conditions of road following: on the route, road in view, target passed.

Each is a node of the `FollowSidewalk` subtree (docs/design.md#road-following) and reads the subtree's
shared `RoadState`. Never RUNNING.
"""

from __future__ import annotations

from py_trees.common import Status

from bt_nav import geo
from bt_nav.behaviours.road_state import RoadNode, RoadState
from bt_nav.blackboard import keys
from bt_nav.blackboard.mission import MissionState
from bt_nav.blackboard.sensors import GpsFix, Heading


class OnRoute(RoadNode):
    """SUCCESS while there is a target and the mission is in route mode; FAILURE in shortcut mode.

    In shortcut mode (after a skip) the direct GPS bearing drives, as the lab's skip switch did.
    """

    def __init__(self, road: RoadState, name: str = "OnRoute") -> None:
        super().__init__(road, name, keys.MISSION)

    def update(self) -> Status:
        """Test the mission's target and mode."""
        mission: MissionState = self.board.get(keys.MISSION)
        if mission.target is None:
            self.feedback_message = "no target: mission complete"
            return Status.FAILURE
        if mission.mode == "shortcut":
            self.feedback_message = f"shortcut mode: direct GPS bearing to {mission.target.name}"
            return Status.FAILURE
        self.feedback_message = f"route mode: {mission.target.name}"
        return Status.SUCCESS


class RoadInView(RoadNode):
    """SUCCESS with a camera frame younger than `max_frame_age_s` and no hand-over in force, else FAILURE.

    After the road was lost (and any search for it failed) road following hands over for one hold:
    this condition fails until then, so the next branch drives.
    """

    def __init__(self, road: RoadState, name: str = "RoadInView") -> None:
        super().__init__(road, name, keys.CAMERA)

    def update(self) -> Status:
        """Check the frame's age and the hand-over hold."""
        if self.road.fresh_frame(self.board.get(keys.CAMERA), self.now()) is None:
            self.feedback_message = "no fresh camera frame"
            return Status.FAILURE
        if self.now() < self.road.no_road_until_s:
            self.feedback_message = "no road in view"
            return Status.FAILURE
        self.feedback_message = "camera frame"
        return Status.SUCCESS


class TargetPassed(RoadNode):
    """SUCCESS once the road has led past the target of this leg, else FAILURE.

    The target has been passed when, ahead earlier in the leg, it has stayed `passed_angle_deg` or
    more off the true heading for `passed_for_s` (so that a swing of the heading at a corner does not
    count, nor does the deliberate turn of a road search); it stays passed for the rest of the leg.
    Where the GPS error is large a fix inside the arrival radius may never come from the path, while
    driving toward the measured bearing still brings one. Without a fresh fix, or inside the arrival
    radius, nothing is judged (FAILURE).
    """

    def __init__(self, road: RoadState, name: str = "TargetPassed") -> None:
        super().__init__(road, name, keys.GPS, keys.HEADING, keys.MISSION)
        self.emits()  # road_passed_target

    def update(self) -> Status:
        """Judge the target's bearing from the latest fix and heading."""
        mission: MissionState = self.board.get(keys.MISSION)
        target, road, cfg = mission.target, self.road, self.road.config
        if target is not None and mission.leg == road.leg_passed:
            self.feedback_message = led_past_message(target.name)
            return Status.SUCCESS
        fix: GpsFix | None = self.board.get(keys.GPS)
        heading: Heading | None = self.board.get(keys.HEADING)
        self.feedback_message = "not passed"
        if target is None or fix is None or heading is None or self.now() - fix.time_s > cfg.max_fix_age_s:
            return Status.FAILURE
        located = road.tracker.locate(fix, target)
        if located.distance_m < cfg.arrival_radius_m:
            return Status.FAILURE
        if not self._led_past(mission, geo.signed_turn_deg(heading.true_deg, located.bearing_deg)):
            return Status.FAILURE
        self.emit("road_passed_target", target=target.name, distance_m=round(located.distance_m, 1))
        self.feedback_message = led_past_message(target.name)
        return Status.SUCCESS

    def _led_past(self, mission: MissionState, turn_deg: float) -> bool:
        """Whether the target, ahead earlier in this leg, has stayed `passed_angle_deg` or more off course."""
        road, this_leg = self.road, mission.leg
        ahead = abs(turn_deg) < road.config.passed_angle_deg
        if ahead:
            road.leg_ahead = this_leg
        if ahead or road.leg_ahead != this_leg or road.search_until_s is not None:
            road.behind_since_s = None
            return False
        if road.behind_since_s is None:
            road.behind_since_s = self.now()
        if self.now() - road.behind_since_s < road.config.passed_for_s:
            return False
        road.leg_passed = this_leg
        return True


def led_past_message(target_name: str) -> str:
    """The feedback of a leg whose target the road has led past."""
    return f"road led past {target_name}: direct GPS bearing"

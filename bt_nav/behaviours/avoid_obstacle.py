"""The sonar reflex: ObstacleAhead (condition) and AvoidObstacle (action), DESIGN.md §5."""

from __future__ import annotations

from py_trees.common import Status

from bt_nav.behaviours.base import NavBehaviour
from bt_nav.blackboard import keys
from bt_nav.blackboard.command import MotorCommand, PulseMap
from bt_nav.blackboard.sensors import SonarRanges
from bt_nav.errors import ConfigError

TEN_INCHES_M = 0.254
"""The lab robot's obstacle threshold: 10 inches."""


def _check_threshold(threshold_m: float) -> float:
    if not threshold_m > 0.0:
        raise ConfigError(f"Expected `threshold_m` > 0, actually: {threshold_m}")
    return threshold_m


def nearest_side(sonar: SonarRanges | None, threshold_m: float) -> str | None:
    """Which sonar sees an obstacle inside the threshold, by the robot's priority: centre, left, right."""
    if sonar is None:
        return None
    for side, range_m in (("centre", sonar.centre_m), ("left", sonar.left_m), ("right", sonar.right_m)):
        if range_m < threshold_m:
            return side
    return None


class ObstacleAhead(NavBehaviour):
    """SUCCESS while any sonar reads closer than the threshold, else FAILURE (never RUNNING).

    Args:
        name: Node name.
        threshold_m: Range below which an echo counts as an obstacle, in metres (10 in by default).
    """

    def __init__(self, name: str = "ObstacleAhead", threshold_m: float = TEN_INCHES_M) -> None:
        super().__init__(name)
        self.threshold_m = _check_threshold(threshold_m)
        self.reads(keys.SONAR)

    def update(self) -> Status:
        """Check the three sonars."""
        side = nearest_side(self.board.get(keys.SONAR), self.threshold_m)
        self.feedback_message = f"obstacle {side}" if side else "clear"
        return Status.SUCCESS if side else Status.FAILURE


class AvoidObstacle(NavBehaviour):
    """Override navigation while an obstacle is close; RUNNING while avoiding, SUCCESS once clear.

    Centre obstacle -> stop; left -> slow + sharp right; right -> slow + sharp left (the lab robot's
    rule). A static obstacle dead ahead would hold the robot forever, so after `escape_after_s` of a
    continuous centre block the robot turns sharply toward the side with more clearance; set it to
    None for the paper's pure stop.

    Args:
        name: Node name.
        threshold_m: Range below which an echo counts as an obstacle, in metres (10 in by default).
        escape_after_s: Clock seconds stopped at a centre obstacle before turning away (None: never).
        pulses: The robot's RC pulse map.
    """

    def __init__(
        self,
        name: str = "AvoidObstacle",
        threshold_m: float = TEN_INCHES_M,
        escape_after_s: float | None = 3.0,
        pulses: PulseMap | None = None,
    ) -> None:
        super().__init__(name)
        self.threshold_m = _check_threshold(threshold_m)
        if escape_after_s is not None and not escape_after_s >= 0.0:
            raise ConfigError(f"Expected `escape_after_s` >= 0 or None, actually: {escape_after_s}")
        self.escape_after_s = escape_after_s
        self.pulses = pulses or PulseMap()
        self._last_side: str | None = None
        self._blocked_since_s: float | None = None
        self.reads(keys.SONAR)
        self.writes(keys.MOTOR)

    def initialise(self) -> None:
        """A new avoidance episode: the next obstacle seen is logged."""
        self._last_side = None
        self._blocked_since_s = None

    def update(self) -> Status:
        """Command the reflex for the side that sees the obstacle."""
        sonar: SonarRanges | None = self.board.get(keys.SONAR)
        side = nearest_side(sonar, self.threshold_m)
        if side is None:
            self.feedback_message = "clear"
            return Status.SUCCESS
        assert sonar is not None
        if side == "centre":
            self._blocked_since_s = self._blocked_since_s if self._blocked_since_s is not None else self.now()
            if self.escape_after_s is not None and self.now() - self._blocked_since_s >= self.escape_after_s:
                side = "escape_left" if sonar.left_m > sonar.right_m else "escape_right"
        else:
            self._blocked_since_s = None
        p = self.pulses
        throttle, steering = {
            "centre": (p.throttle_stop_us, p.steer_none_us),
            "left": (p.throttle_slow_us, p.steer_sharp_right_us),
            "right": (p.throttle_slow_us, p.steer_sharp_left_us),
            "escape_left": (p.throttle_slow_us, p.steer_sharp_left_us),
            "escape_right": (p.throttle_slow_us, p.steer_sharp_right_us),
        }[side]
        self.board.set(keys.MOTOR, MotorCommand(throttle, steering, self.name))
        if side != self._last_side:
            ranges = {"left_m": sonar.left_m, "centre_m": sonar.centre_m, "right_m": sonar.right_m}
            self.emit("obstacle", side=side, **ranges)
            self._last_side = side
        self.feedback_message = f"avoiding obstacle: {side}"
        return Status.RUNNING

"""GoToWaypoint: steer toward the current target by GPS bearing vs true heading.

Arrival and steering follow docs/design.md#mission-rules and docs/design.md#coordinates-and-navigation.
"""

from __future__ import annotations

from typing import Any

from py_trees.common import Status
from pydantic import Field

from bt_nav.behaviours.base import NavBehaviour
from bt_nav.behaviours.config import (
    ARRIVAL_RADIUS_M,
    MAX_FIX_AGE_S,
    ArrivalRadius,
    BehaviourConfig,
    MaxFixAge,
    Throttle,
    configure,
)
from bt_nav.behaviours.navigation import TargetTracker, approach_target
from bt_nav.blackboard import keys
from bt_nav.blackboard.command import PulseMap
from bt_nav.policies.steering import BangBangSteering, SteeringLaw


class GoToWaypointConfig(BehaviourConfig):
    """Parameters of `GoToWaypoint` (YAML node `go_to_waypoint`)."""

    arrival_radius_m: ArrivalRadius = ARRIVAL_RADIUS_M
    max_fix_age_s: MaxFixAge = MAX_FIX_AGE_S
    throttle: Throttle = Field(
        "fast", description="Named throttle pulse to drive at (fast: as the lab's patience app)."
    )
    steering: SteeringLaw | None = Field(None, description="Steering law (bang-bang by default).")


class GoToWaypoint(NavBehaviour):
    """Drive toward the mission's current target; SUCCESS on the first fix inside the arrival radius.

    RUNNING while driving. With no fix younger than `max_fix_age_s` (or no heading) it commands a stop
    and stays RUNNING: the robot waits for the sensors rather than driving blind. FAILURE only when
    there is no target (the mission is complete).

    Args:
        name: Node name.
        config: The parameters (`GoToWaypointConfig`; `fast` throttle is what the lab's patience app
            drove at, UCI-ABR/ABR_Saliency `Main_activity.onCameraFrame`).
        pulses: The robot's RC pulse map.
        **overrides: Fields of `GoToWaypointConfig` given as keywords, checked by the same model.

    Raises:
        ConfigError: An override is unknown or out of range.
    """

    def __init__(
        self,
        name: str = "GoToWaypoint",
        config: GoToWaypointConfig | None = None,
        pulses: PulseMap | None = None,
        **overrides: Any,
    ) -> None:
        super().__init__(name)
        self.config = config = configure(GoToWaypointConfig, config, overrides, name)
        self.pulses = pulses or PulseMap()
        self.throttle_us = (
            self.pulses.throttle_fast_us if config.throttle == "fast" else self.pulses.throttle_slow_us
        )
        self.steering = config.steering or BangBangSteering()
        self.tracker = TargetTracker()
        self.reads(keys.GPS, keys.HEADING, keys.MISSION)
        self.writes(keys.MOTOR)
        self.emits()  # sensor_lost / sensor_back

    def update(self) -> Status:
        """Arrive, steer, or wait for a fresh fix."""
        cfg = self.config
        leg = approach_target(self, self.tracker, cfg.arrival_radius_m, cfg.max_fix_age_s, self.pulses)
        if isinstance(leg, Status):
            return leg
        steering_us = self.steering.steering_us(leg.turn_deg, self.pulses)
        self.command(self.throttle_us, steering_us, leg.target)  # the goal, for an autopilot that navigates
        self.say("{} {:.0f} m, turn {:+.0f}°", leg.target.name, leg.located.distance_m, leg.turn_deg)
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        """Stop driving when cancelled or done: the command this tick wrote does not outlive the node."""
        self.release_motors()

"""The DQN's action turn table, derived from the robot model at the throttle pulse it drives at.

The waypoint tie-break (`bt_nav.policies.dqn.choose_toward`) needs each action's expected heading
change over one hold. It depends on the pulse: the shipped robot turns 77-103 degrees a second at
`slow` and 35-46 at `fast`. Training computes the table here, where the simulator's robot model is
known, and stores it with the checkpoint (`DQNConfig.action_turn_deg`, with `throttle_us`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from bt_nav.policies.road import turn_over_hold_deg
from bt_nav.sim import robot as kinematics
from bt_nav.sim.robot import RobotConfig
from bt_nav.sim.robot_file import default_robot
from bt_nav.sim.world import World


def action_turns_deg(
    steering_us: Sequence[int],
    throttle_us: int,
    hold_s: float,
    world: World,
    robot: RobotConfig | None = None,
) -> tuple[float, ...]:
    """Heading change of each steering pulse held `hold_s` from straight, on the world's paving, degrees.

    Args:
        steering_us: Steering pulse of each action, µs.
        throttle_us: Throttle pulse driven at, µs.
        hold_s: Seconds each action is held.
        world: The park (for the paving's turn efficiency).
        robot: The robot model (default: the shipped, calibrated robot).

    Returns:
        One turn per action, clockwise positive, rounded to 0.1 degree.
    """
    robot = robot or default_robot()
    steering = np.asarray(steering_us, dtype=float)
    _, yaw_rps = kinematics.commanded_motion(np.full_like(steering, throttle_us), steering, robot)
    efficiency = world.terrain_classes[world.sidewalk_id].turn_efficiency
    return tuple(
        round(turn_over_hold_deg(math.degrees(float(rate)) * efficiency, hold_s, robot.yaw_tau_s), 1)
        for rate in yaw_rps
    )

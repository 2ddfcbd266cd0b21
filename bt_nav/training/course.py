"""Driving a policy along a fixed course in the env and measuring how far it got and how much on paving."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from bt_nav.training.sidewalk_env import Observation, SidewalkFollowEnv


@dataclass(frozen=True, slots=True)
class CourseResult:
    """How one drive along a course went: how far it got along the course, and how much on paving.

    Both matter: a policy that U-turns can keep every metre on paving while getting nowhere.

    Args:
        distance_m: Distance driven (odometer), metres.
        on_sidewalk_m: Distance driven on paved ground, metres.
        progress_m: Route progress, start to end: how much closer the course's end came along its
            waypoints (negative if the drive went back).
        steps: Actions taken.
    """

    distance_m: float
    on_sidewalk_m: float
    progress_m: float
    steps: int

    @property
    def on_sidewalk_fraction(self) -> float:
        """Fraction of the distance driven on the sidewalk."""
        return self.on_sidewalk_m / self.distance_m if self.distance_m > 0 else 0.0


def drive_course(
    env: SidewalkFollowEnv, choose: Callable[[Observation, dict[str, Any]], int], seed: int = 0
) -> CourseResult:
    """Drive one episode with a policy; measure route progress and distance on the sidewalk.

    Args:
        env: The environment (typically with a fixed `course`, `max_distance_m` and no termination
            off the sidewalk).
        choose: Picks an action from the observation and the step's info.
        seed: Reset seed.

    Returns:
        Distance, on-sidewalk distance, route progress and actions taken.
    """
    obs, info = env.reset(seed=seed)
    start_m = float(info["route_remaining_m"])
    steps, done = 0, False
    while not done:
        obs, _, terminated, truncated, info = env.step(np.int64(choose(obs, info)))
        steps += 1
        done = terminated or truncated
    progress_m = start_m - float(info["route_remaining_m"])
    return CourseResult(float(info["distance_m"]), float(info["on_sidewalk_m"]), progress_m, steps)

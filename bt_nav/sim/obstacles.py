"""The world's obstacles as arrays, and the subset near a batch of robots for collisions and sonars."""

from __future__ import annotations

import math

import numpy as np

from bt_nav.sim.world_model import BoolArray, FloatArray, WorldModel

NEAR_MARGIN_M = 2.0
"""How far the robots may move before the obstacles near them are gathered again, m."""
REACH_SLACK_M = 0.5
"""Added to a sonar's reach when leaving obstacles out, far above any rounding in the ray origins, m."""


def world_obstacles(world: WorldModel) -> tuple[FloatArray, FloatArray]:
    """The world's round obstacles, shape (K, 3), and straight ones, shape (L, 5)."""
    circles = np.asarray(world.obstacle_circles, dtype=float).reshape(-1, 3)
    segments = np.asarray(world.obstacle_segments, dtype=float).reshape(-1, 5)
    return circles, segments


class NearObstacles:
    """The obstacles within reach of a batch of robots, gathered again when one leaves a box around them.

    An obstacle farther than `reach_m` from every point of the box cannot touch a robot's disc inside
    it nor give a sonar echo within range, so collision tests and ray casts against only these give
    the same answers as against all of them, for less work (a park has hundreds of obstacles, a robot
    is near a few).

    Args:
        circles: Round obstacles, shape (K, 3).
        segments: Straight obstacles, shape (L, 5).
        reach_m: Farthest distance from a robot's centre at which an obstacle can matter, m.
    """

    def __init__(self, circles: FloatArray, segments: FloatArray, reach_m: float) -> None:
        self._all_circles, self._all_segments = circles, segments
        self._circle_reach = circles[:, 2] + reach_m
        self._segment_centres = 0.5 * (segments[:, 0:2] + segments[:, 2:4])
        half = 0.5 * np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])
        self._segment_reach = half + segments[:, 4] + reach_m
        self._box = (math.inf, math.inf, -math.inf, -math.inf)
        self.circles, self.segments = circles[:0], segments[:0]

    def around(self, east_m: FloatArray, north_m: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The round and straight obstacles that may matter to robots at these positions."""
        e_lo, e_hi, n_lo, n_hi = east_m.min(), east_m.max(), north_m.min(), north_m.max()
        e0, n0, e1, n1 = self._box
        if not (e0 <= e_lo and e_hi <= e1 and n0 <= n_lo and n_hi <= n1):
            box = (
                float(e_lo) - NEAR_MARGIN_M,
                float(n_lo) - NEAR_MARGIN_M,
                float(e_hi) + NEAR_MARGIN_M,
                float(n_hi) + NEAR_MARGIN_M,
            )
            self._box = box
            self.circles = self._all_circles[_within(box, self._all_circles[:, :2], self._circle_reach)]
            self.segments = self._all_segments[_within(box, self._segment_centres, self._segment_reach)]
        return self.circles, self.segments


def _within(box: tuple[float, float, float, float], centres: FloatArray, reach_m: FloatArray) -> BoolArray:
    """True for the centres nearer than their reach to some point of the box (e0, n0, e1, n1)."""
    de = centres[:, 0] - np.clip(centres[:, 0], box[0], box[2])
    dn = centres[:, 1] - np.clip(centres[:, 1], box[1], box[3])
    near: BoolArray = de * de + dn * dn < reach_m * reach_m
    return near

"""The turn rate fitted on recorded turns: the steering mix whose commanded turns match the courses recorded.

A turn's simulated course change is s x Theta(m): the speed scale s, times the sum over the commands
sent between two straight ones of the pulse curve's yaw rate at speed scale 1 and steering mix m, times
the surface's turn efficiency, times the time each was held (the yaw rate's lag keeps that area). The
mix is the one whose changes fit the recorded ones best in precision-weighted least squares (angles
wrapped), searched on `MIX_GRID` in every bootstrap resample and refined between its neighbours for the
estimate itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import minimize_scalar

from bt_nav.experiments.run_stretches import Turn
from bt_nav.sim.robot import RobotConfig, commanded_motion
from bt_nav.sim.world_model import FloatArray

MIX_GRID = np.round(np.arange(0.05, 2.0 + 1e-9, 0.01), 2)
"""Steering mixes searched (the model's default is 0.5)."""


def fit_turn_rate(
    turns: Sequence[Turn], weights: FloatArray, scales: FloatArray, robot: RobotConfig
) -> tuple[float, FloatArray]:
    """The steering mix of the data (row 0 of `weights` and `scales`), and that of every resample after it.

    Args:
        turns: The turns.
        weights: How often each turn is drawn, one row per resample (row 0: the data as they are).
        scales: The speed scale fitted in each resample.
        robot: The current robot (its pulse curve and track).
    """
    observed = np.array([t.course_change_rad for t in turns])
    precision = np.array([1.0 / t.course_variance for t in turns])
    mixes = fit_steering_mix(weights * precision, scales, observed, turn_angles(turns, robot))
    return _refined_mix(float(scales[0]), observed, turns, robot, float(mixes[0])), mixes[1:]


def turn_angles(turns: Sequence[Turn], robot: RobotConfig) -> FloatArray:
    """Each turn's simulated course change at speed scale 1 for each steering mix of `MIX_GRID`, (G, J)."""
    angles = np.zeros((len(MIX_GRID), len(turns)))
    for g, mix in enumerate(MIX_GRID):
        trial = robot.model_copy(update={"speed_scale": 1.0, "steering_mix": float(mix)})
        for j, turn in enumerate(turns):
            _, yaw = commanded_motion(turn.throttle_us, turn.steering_us, trial)
            angles[g, j] = float(np.sum(yaw * turn.duration_s)) * turn.surface.turn_efficiency
    return angles


def fit_steering_mix(
    weights: FloatArray, scale: FloatArray, observed: FloatArray, angles: FloatArray
) -> FloatArray:
    """Per row of turn weights, the grid's steering mix whose course changes fit the recorded ones best.

    The weights include each turn's precision (1 / the variance of its recorded course change).
    """
    cost = np.empty((len(weights), len(MIX_GRID)))
    for g in range(len(MIX_GRID)):
        miss = (
            np.remainder(observed[None, :] - scale[:, None] * angles[g][None, :] + math.pi, math.tau)
            - math.pi
        )
        cost[:, g] = np.sum(weights * miss**2, axis=1)
    best: FloatArray = MIX_GRID[np.argmin(cost, axis=1)]
    return best


def _refined_mix(
    scale: float, observed: FloatArray, turns: Sequence[Turn], robot: RobotConfig, near: float
) -> float:
    """The point estimate of the steering mix, refined between the grid's neighbours of `near`."""

    def cost(mix: float) -> float:
        trial = robot.model_copy(update={"speed_scale": scale, "steering_mix": mix})
        total = 0.0
        for turn, change in zip(turns, observed, strict=True):
            _, yaw = commanded_motion(turn.throttle_us, turn.steering_us, trial)
            angle = float(np.sum(yaw * turn.duration_s)) * turn.surface.turn_efficiency
            total += math.remainder(change - angle, math.tau) ** 2 / turn.course_variance
        return total

    step = float(MIX_GRID[1] - MIX_GRID[0])
    bounds = (max(near - step, float(MIX_GRID[0])), min(near + step, float(MIX_GRID[-1])))
    return float(minimize_scalar(cost, bounds=bounds, method="bounded").x)

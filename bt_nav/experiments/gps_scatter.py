"""Straight-line fits of fixes, and what the world's GPS model says their slope's noise and scatter should be.

The simulator's GPS error (`bt_nav.sim.gps`) is, per axis, a Gauss-Markov bias (sigma, tau) plus white
noise. For fixes taken while the robot drives straight at a steady speed a least-squares line in time
takes out the motion, so what is left, and how uncertain the fitted velocity is, follow from that model's
covariance alone; scaled by k, both the scatter's variance and the slope's scale by k².
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bt_nav.sim.world_model import FloatArray, WorldModel

CHUNK_FIXES = 10
"""Fixes per scatter chunk: short enough that the heading's drift bends no chunk's line (about 0.1 m
over 7 m), long enough to leave 8 of its 10 residuals free."""
MIN_CHUNK_FIXES = 5
"""Fewest fixes of a chunk (the rest of a straight command's fixes after its whole chunks)."""


@dataclass(frozen=True, slots=True)
class Scatter:
    """The fixes of part of one straight command about their fitted line, and what the GPS model expects.

    Args:
        block: The block of time it lies in, numbered across the runs (the bootstrap's unit).
        residual_m2: Squared residuals about the line, east and north, summed, m².
        expected_m2: Their expected sum under the world's GPS model at scale 1, m².
        fixes: Its fixes.
    """

    block: int
    residual_m2: float
    expected_m2: float
    fixes: int


def line_fit(t_s: FloatArray, values: FloatArray) -> tuple[float, FloatArray]:
    """Slope and residuals of a least-squares straight line through (t, value)."""
    centred = t_s - t_s.mean()
    slope = float(np.dot(centred, values - values.mean()) / np.dot(centred, centred))
    residuals: FloatArray = values - values.mean() - slope * centred
    return slope, residuals


def gps_expectations(
    world: WorldModel, t_s: FloatArray, east_m: FloatArray, north_m: FloatArray
) -> tuple[float, float]:
    """A line fit of fixes under the world's GPS model: its slope's variance, and its squared residuals.

    The errors' covariance C per axis comes from the quality at each fix (a pair's tau the mean of
    theirs). The slope is a'e for a = (t - mean t) / sum (t - mean t)², so its variance is a'Ca; the
    residuals are (I - H) e for the fit's hat matrix H, so their expected sum of squares over both axes
    is 2 trace((I - H) C).
    """
    quality = world.gps_quality_at(east_m, north_m)
    sigma, tau = np.asarray(quality.sigma_m, dtype=float), np.asarray(quality.tau_s, dtype=float)
    lag = np.abs(t_s[:, None] - t_s[None, :])
    covariance = np.outer(sigma, sigma) * np.exp(-lag / (0.5 * (tau[:, None] + tau[None, :])))
    covariance += np.diag(np.asarray(quality.white_sigma_m, dtype=float) ** 2)
    design = np.column_stack([np.ones_like(t_s), t_s - t_s.mean()])
    hat = design @ np.linalg.solve(design.T @ design, design.T)
    slope = design[:, 1] / np.dot(design[:, 1], design[:, 1])
    return float(slope @ covariance @ slope), 2.0 * float(np.trace((np.eye(len(t_s)) - hat) @ covariance))


def scatter_chunks(
    world: WorldModel, block: int, t_s: FloatArray, east_m: FloatArray, north_m: FloatArray
) -> list[Scatter]:
    """The scatter of one straight command's fixes, `CHUNK_FIXES` at a time (whatever surface they lie on)."""
    chunks = []
    for start in range(0, len(t_s), CHUNK_FIXES):
        part = slice(start, start + CHUNK_FIXES)
        t, east, north = t_s[part], east_m[part], north_m[part]
        if len(t) < MIN_CHUNK_FIXES:
            continue
        _, east_residuals = line_fit(t, east)
        _, north_residuals = line_fit(t, north)
        residual = float(np.sum(east_residuals**2) + np.sum(north_residuals**2))
        chunks.append(Scatter(block, residual, gps_expectations(world, t, east, north)[1], len(t)))
    return chunks

"""Phone GPS model: Gauss-Markov bias plus white noise, dropouts and held fixes, at 1 Hz.

Description:
    The position error per axis is a first-order Gauss-Markov bias ``b`` plus white noise ``w``.
    Between fixes ``dt`` apart the bias is updated with the exact discretisation
    ``b' = phi b + sigma sqrt(1 - phi^2) n`` with ``phi = exp(-dt / tau)``, so its stationary standard
    deviation is ``sigma`` and its autocorrelation ``exp(-lag / tau)`` whatever the fix rate. Sigma,
    tau, the white sigma, the dropout rate and the hold probability come from the world's
    GPS-quality field at the robot's true position (phone GPS: about 2-5 m RMS in the open and
    10-20 m with tau of 60-180 s under canopy or between tall buildings, issue 5).

    At each fix instant a fix is missed with probability ``1 - exp(-rate dt)`` (the bias still
    evolves), or, with probability ``hold_prob``, the previous fix is delivered again with the same
    position and accuracy (a phone repeating its cached location). Random draws per fix are fixed in
    number, whatever happens, so trials with the same seed stay aligned.

Observation Space:
    ===================  ======  ==========================================================
    output               unit    meaning
    ===================  ======  ==========================================================
    east_m, north_m      m       measured position in the world frame (to WGS84 by the frame)
    accuracy_m           m       the receiver's 68 % horizontal accuracy estimate
    delivered            bool    a fix came out at this instant (new or held)
    ===================  ======  ==========================================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from bt_nav.sim.world_model import BoolArray, FloatArray, GpsQualityModel

NORMALS_PER_FIX = 5
"""Standard normal draws per robot per fix: bias east, bias north, white east, white north, accuracy."""
UNIFORMS_PER_FIX = 2
"""Uniform draws per robot per fix: dropout, hold."""
_RADIUS_68_PER_SIGMA = 1.5096
"""Radius holding 68 % of a circular 2-D Gaussian, in units of its per-axis sigma (sqrt(-2 ln 0.32))."""


class GpsConfig(BaseModel):
    """Timing and reporting of the simulated phone GPS."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    period_s: float = Field(
        1.0, gt=0.0, description="Interval between fixes: the app asked for 1000 ms (docs/design.md#time), s."
    )
    first_fix_s: float = Field(
        1.0, ge=0.0, description="Time of the first fix after the start (assumed warm start), s."
    )
    accuracy_log_sigma: float = Field(
        0.25,
        ge=0.0,
        description="Log-normal spread of the reported accuracy around its nominal value "
        "(assumed: phones' estimates wander by a few tens of percent).",
    )
    min_accuracy_m: float = Field(2.0, ge=0.0, description="Smallest accuracy a phone reports (assumed), m.")


@dataclass(slots=True)
class GpsState:
    """Per-robot GPS state between fixes.

    Args:
        bias_m: Gauss-Markov bias, shape (N, 2): east, north, m.
        east_m: East of the last delivered fix, m (NaN before the first).
        north_m: North of the last delivered fix, m (NaN before the first).
        accuracy_m: Accuracy of the last delivered fix, m (NaN before the first).
        fix_count: Fixes delivered so far (held ones included).
        last_fix_s: Time of the last delivered fix, s (NaN before the first).
    """

    bias_m: FloatArray
    east_m: FloatArray
    north_m: FloatArray
    accuracy_m: FloatArray
    fix_count: np.ndarray[tuple[int], np.dtype[np.int64]]
    last_fix_s: FloatArray

    @classmethod
    def stationary(cls, quality: GpsQualityModel, normals: FloatArray) -> GpsState:
        """A state whose bias is drawn from the stationary distribution at the start.

        Args:
            quality: GPS quality at each robot's start position.
            normals: Standard normal draws, shape (N, >= 2).
        """
        n = normals.shape[0]
        nan = np.full(n, np.nan)
        bias = normals[:, :2] * np.asarray(quality.sigma_m, dtype=float)[:, None]
        return cls(bias, nan.copy(), nan.copy(), nan.copy(), np.zeros(n, dtype=np.int64), nan.copy())

    @property
    def has_fix(self) -> BoolArray:
        """True for robots that have had at least one fix."""
        has: BoolArray = self.fix_count > 0
        return has


def advance_bias(
    bias_m: FloatArray, sigma_m: FloatArray, tau_s: FloatArray, dt_s: float, normals: FloatArray
) -> FloatArray:
    """Exact one-step update of a first-order Gauss-Markov process (per axis).

    Args:
        bias_m: Current bias, shape (N, 2), m.
        sigma_m: Stationary standard deviation per robot, m.
        tau_s: Correlation time per robot, s.
        dt_s: Time since the last update, s.
        normals: Standard normal draws, shape (N, 2).

    Returns:
        The new bias, shape (N, 2), m.
    """
    phi = np.exp(-dt_s / np.asarray(tau_s, dtype=float))[:, None]
    spread = (
        (np.asarray(sigma_m, dtype=float)[:, None])
        * np.sqrt(-np.expm1(-2.0 * dt_s / np.asarray(tau_s, dtype=float)))[:, None]
    )
    new_bias: FloatArray = phi * bias_m + spread * normals
    return new_bias


def reported_accuracy_m(quality: GpsQualityModel, normals: FloatArray, config: GpsConfig) -> FloatArray:
    """The receiver's 68 % accuracy estimate: nominal from the local error budget, log-normal spread."""
    sigma = np.hypot(np.asarray(quality.sigma_m, dtype=float), np.asarray(quality.white_sigma_m, dtype=float))
    nominal = _RADIUS_68_PER_SIGMA * sigma * np.exp(config.accuracy_log_sigma * normals)
    accuracy: FloatArray = np.maximum(nominal, config.min_accuracy_m)
    return accuracy


def sample_fix(
    state: GpsState,
    true_east_m: FloatArray,
    true_north_m: FloatArray,
    quality: GpsQualityModel,
    normals: FloatArray,
    uniforms: FloatArray,
    time_s: float,
    config: GpsConfig,
) -> BoolArray:
    """Advance the error model to a fix instant and deliver fixes (updates `state` in place).

    Args:
        state: GPS state per robot.
        true_east_m: True east position per robot, m.
        true_north_m: True north position per robot, m.
        quality: GPS quality at the true positions.
        normals: Standard normal draws, shape (N, `NORMALS_PER_FIX`).
        uniforms: Uniform [0, 1) draws, shape (N, `UNIFORMS_PER_FIX`).
        time_s: Time of this fix instant, s.
        config: GPS timing and reporting.

    Returns:
        True for robots to which a fix (new or held) was delivered.
    """
    state.bias_m = advance_bias(
        state.bias_m, quality.sigma_m, quality.tau_s, config.period_s, normals[:, 0:2]
    )
    dropout_p = -np.expm1(-np.asarray(quality.dropout_rate_hz, dtype=float) * config.period_s)
    delivered = uniforms[:, 0] >= dropout_p
    held = delivered & state.has_fix & (uniforms[:, 1] < np.asarray(quality.hold_prob, dtype=float))
    new = delivered & ~held
    white = normals[:, 2:4] * np.asarray(quality.white_sigma_m, dtype=float)[:, None]
    state.east_m = np.where(new, true_east_m + state.bias_m[:, 0] + white[:, 0], state.east_m)
    state.north_m = np.where(new, true_north_m + state.bias_m[:, 1] + white[:, 1], state.north_m)
    accuracy = reported_accuracy_m(quality, normals[:, 4], config)
    state.accuracy_m = np.where(new, accuracy, state.accuracy_m)
    state.fix_count = state.fix_count + delivered
    state.last_fix_s = np.where(delivered, time_s, state.last_fix_s)
    return delivered

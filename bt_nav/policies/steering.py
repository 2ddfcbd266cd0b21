"""Steering laws: turn a heading error into a steering pulse (docs/design.md#coordinates-and-navigation)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from bt_nav.blackboard.command import PulseMap


class BangBangSteering(BaseModel):
    """The paper's law: straight inside the dead band, else a fixed turn toward the shorter side.

    Args:
        dead_band_deg: No turn while |bearing - heading| is below this, in degrees.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    law: Literal["bang_bang"] = "bang_bang"
    dead_band_deg: float = Field(10.0, ge=0.0, le=180.0)

    def steering_us(self, turn_deg: float, pulses: PulseMap) -> int:
        """Steering pulse for a signed turn (positive = target to the right), in µs."""
        if abs(turn_deg) < self.dead_band_deg:
            return pulses.steer_none_us
        return pulses.steer_right_us if turn_deg > 0.0 else pulses.steer_left_us


class ProportionalSteering(BaseModel):
    """Steering proportional to the heading error outside a dead band, saturating at the sharp pulses.

    Args:
        dead_band_deg: No turn while |bearing - heading| is below this, in degrees.
        gain_us_per_deg: Pulse offset per degree of heading error beyond the dead band.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    law: Literal["proportional"] = "proportional"
    dead_band_deg: float = Field(3.0, ge=0.0, le=180.0)
    gain_us_per_deg: float = Field(2.5, gt=0.0, le=1000.0)  # 1000 µs/deg: full lock at 1° of error

    def steering_us(self, turn_deg: float, pulses: PulseMap) -> int:
        """Steering pulse for a signed turn (positive = target to the right), in µs."""
        magnitude = abs(turn_deg) - self.dead_band_deg
        if magnitude <= 0.0:
            return pulses.steer_none_us
        offset = self.gain_us_per_deg * magnitude
        if turn_deg > 0.0:
            return min(pulses.steer_sharp_right_us, round(pulses.steer_none_us + offset))
        return max(pulses.steer_sharp_left_us, round(pulses.steer_none_us - offset))


SteeringLaw = Annotated[BangBangSteering | ProportionalSteering, Field(discriminator="law")]
"""Either steering law, chosen by its `law` field."""

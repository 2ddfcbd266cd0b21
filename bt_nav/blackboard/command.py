"""The motor command and the RC pulse widths that realise it on the robot (docs/design.md#the-robot)."""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

from bt_nav.blackboard.mission import Waypoint

PULSE_MIN_US = 1000
PULSE_MAX_US = 2000
PULSE_NEUTRAL_US = 1500
_HALF_RANGE_US = 500.0


def clamp_pulse(pulse_us: int) -> int:
    """Clamp an RC pulse width to the servo range [1000, 2000] µs."""
    return max(PULSE_MIN_US, min(PULSE_MAX_US, int(pulse_us)))


class PulseMap(BaseModel):
    """The robot's named RC pulses in microseconds; defaults are the lab's robot app.

    Steering below 1500 µs turns left (counter-clockwise), above turns right. Pulses are strict
    integers: a string or a float in a mission file is an error, not a silent conversion.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    throttle_stop_us: int = Field(1500, ge=PULSE_MIN_US, le=PULSE_MAX_US)
    throttle_slow_us: int = Field(1600, ge=PULSE_MIN_US, le=PULSE_MAX_US)
    throttle_fast_us: int = Field(1700, ge=PULSE_MIN_US, le=PULSE_MAX_US)
    throttle_reverse_us: int = Field(
        1400, ge=PULSE_MIN_US, le=PULSE_MAX_US,
        description="Backing up (the Wild Thumper's ESC reverses below neutral; the lab app never did).",
    )  # fmt: skip
    steer_none_us: int = Field(1500, ge=PULSE_MIN_US, le=PULSE_MAX_US)
    steer_left_us: int = Field(1425, ge=PULSE_MIN_US, le=PULSE_MAX_US)
    steer_right_us: int = Field(1575, ge=PULSE_MIN_US, le=PULSE_MAX_US)
    steer_sharp_left_us: int = Field(1400, ge=PULSE_MIN_US, le=PULSE_MAX_US)
    steer_sharp_right_us: int = Field(1600, ge=PULSE_MIN_US, le=PULSE_MAX_US)


@dataclass(frozen=True, slots=True)
class MotorCommand:
    """Throttle and steering as RC pulse widths (µs), with their normalised values.

    Args:
        throttle_us: Throttle pulse; 1500 is stop, higher drives forward.
        steering_us: Steering pulse; 1500 is straight, lower turns left, higher right.
        source: Name of the behaviour that issued the command (for logs).
        goal: The waypoint the command steers toward, when a behaviour drives to one: a
            robot whose autopilot navigates by itself (ArduPilot in GUIDED) drives there instead of
            taking the pulses. None for every other command (stops, turns away, road following).
    """

    throttle_us: int
    steering_us: int
    source: str = ""
    goal: Waypoint | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "throttle_us", clamp_pulse(self.throttle_us))
        object.__setattr__(self, "steering_us", clamp_pulse(self.steering_us))

    @classmethod
    def neutral(cls, source: str = "stop") -> MotorCommand:
        """The command that stops the robot: both channels at 1500 µs."""
        return cls(PULSE_NEUTRAL_US, PULSE_NEUTRAL_US, source)

    @property
    def throttle(self) -> float:
        """Throttle in [-1, 1]; 0 is stop."""
        return (self.throttle_us - PULSE_NEUTRAL_US) / _HALF_RANGE_US

    @property
    def steering(self) -> float:
        """Steering in [-1, 1]; negative turns left, positive right."""
        return (self.steering_us - PULSE_NEUTRAL_US) / _HALF_RANGE_US

    @property
    def is_neutral(self) -> bool:
        """True when both channels are at neutral."""
        return self.throttle_us == PULSE_NEUTRAL_US and self.steering_us == PULSE_NEUTRAL_US

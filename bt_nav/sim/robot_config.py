"""Physical parameters of the simulated skid-steer robot (`bt_nav.sim.robot` is the model they drive)."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from bt_nav.errors import ConfigError


class RobotConfig(BaseModel):
    """Physical parameters of the simulated robot; defaults model the lab's Wild Thumper 6WD.

    The pulse-to-speed curve has an assumed shape ("slow", 1600 µs, about half of "fast", 1700 µs;
    full throttle about 1.4 times fast) scaled by `speed_scale`; `surface_loss_scale` scales how much
    speed the unpaved surfaces cost. Both are calibrated: the simulated robot must drive the paper's
    Aldrich courses in their 6:40 (road following, on paving) and 6:01 (with shortcuts) (`bt-nav
    experiment calibrate` writes the values to ``bt_nav/worlds/robot.yaml``, which `default_robot` reads).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    mass_kg: float = Field(
        3.3,
        gt=0.0,
        description="Total mass: chassis about 2.7 kg plus phone, IOIO, sonars and battery "
        "(assumed 0.6 kg), kg.",
    )
    track_m: float = Field(
        0.30, gt=0.0, description="Distance between left and right wheel centres (assumed), m."
    )
    body_radius_m: float = Field(
        0.25,
        gt=0.0,
        description="Radius of the circle that bounds the chassis for collisions "
        "(assumed from a roughly 0.43 m x 0.32 m footprint), m.",
    )
    pulse_offsets_us: tuple[float, ...] = Field(
        (0.0, 40.0, 100.0, 200.0, 500.0),
        description="Side pulse offsets from neutral at which `pulse_speeds_mps` apply, µs "
        "(increasing; the first two bound the controller dead-band, assumed ±40 µs).",
    )
    pulse_speeds_mps: tuple[float, ...] = Field(
        (0.0, 0.0, 0.45, 0.85, 1.2),
        description="Wheel ground speed at each offset in `pulse_offsets_us` before `speed_scale` "
        "(the curve's shape is assumed, see class doc), m/s.",
    )
    speed_scale: float = Field(
        1.0,
        gt=0.0,
        description="Factor on `pulse_speeds_mps`: the robot's effective speed on paving, calibrated on "
        "the paper's Aldrich road-following course time (robot.yaml).",
    )
    surface_loss_scale: float = Field(
        1.0,
        ge=0.0,
        description="Factor on the share of the paved speed each surface loses (1 - `speed_factor`), "
        "keeping the surfaces' assumed ratios; calibrated on the paper's Aldrich shortcut course time "
        "(robot.yaml).",
    )
    steering_mix: float = Field(
        0.5,
        gt=0.0,
        description="Fraction of the steering offset added to one side and taken from the other "
        "(assumed: gives a turn radius of about 2 m at fast + turn on pavement).",
    )
    speed_tau_s: float = Field(0.3, gt=0.0, description="Time constant of the speed response (assumed), s.")
    yaw_tau_s: float = Field(0.2, gt=0.0, description="Time constant of the yaw-rate response (assumed), s.")
    rest_speed_mps: float = Field(
        0.01,
        ge=0.0,
        description="Wheel speed below which friction stops a robot commanded to stop (assumed), m/s.",
    )
    slope_speed_gain: float = Field(
        3.0,
        ge=0.0,
        description="Fractional speed loss per unit up-grade (assumed: a 10 % grade costs 30 %, "
        "small geared DC motors slow roughly linearly with load).",
    )
    min_slope_factor: float = Field(
        0.3, gt=0.0, le=1.0, description="Smallest speed factor a slope can impose (assumed)."
    )
    max_slope_factor: float = Field(
        1.1, ge=1.0, description="Largest speed factor a down-slope can impose (assumed)."
    )
    slip_noise: float = Field(
        0.5,
        ge=0.0,
        description="Relative standard deviation of the terrain's slip from step to step (assumed).",
    )
    yaw_noise_rad_per_sqrt_m: float = Field(
        0.01,
        ge=0.0,
        description="Heading random walk per square-root metre driven (assumed: about 2 degrees "
        "of drift over 10 m of nominally straight driving), rad/sqrt(m).",
    )
    yaw_slip_noise: float = Field(
        0.1, ge=0.0, description="Relative standard deviation of the realised yaw rate (assumed)."
    )
    lateral_friction: float = Field(
        0.5,
        ge=0.0,
        description="Lateral (scrubbing) friction coefficient of rubber tyres on park ground "
        "(assumed, typical 0.4-0.7).",
    )

    @model_validator(mode="after")
    def _check_curve(self) -> RobotConfig:
        offsets = np.asarray(self.pulse_offsets_us)
        if len(offsets) != len(self.pulse_speeds_mps) or len(offsets) < 2:
            raise ConfigError(
                "Expected `pulse_offsets_us` and `pulse_speeds_mps` to have the same length >= 2, "
                f"actually: {len(offsets)} and {len(self.pulse_speeds_mps)}"
            )
        if np.any(np.diff(offsets) <= 0.0):
            raise ConfigError(f"Expected `pulse_offsets_us` to increase, actually: {self.pulse_offsets_us}")
        return self

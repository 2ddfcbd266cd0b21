"""Run configuration, resolved once: mission file < environment (BT_NAV_*) < command line.

The mission file gives the world, route, patience and control settings; any of them can be overridden
by an environment variable (`BT_NAV_SEROTONIN=high`, `BT_NAV_SEED=3`, ...) and then by a command-line
option, which pydantic-settings receives as init arguments (its highest priority). A `BT_NAV_*`
variable that names no setting is warned about (with the closest name), not silently ignored.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Literal

from pydantic import Field, ValidationError, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from bt_nav.errors import ConfigError, did_you_mean

log = logging.getLogger(__name__)

ENV_PREFIX = "BT_NAV_"
OTHER_VARIABLES = frozenset({"BT_NAV_TEST_PORT", "BT_NAV_WORLDS"})
"""`BT_NAV_*` variables that are not run settings: the test suite's real-board port, and the folders
searched for worlds by name (`bt_nav.sim.world.WORLDS_VARIABLE`)."""
MAX_RATE_HZ = 1000.0
"""Fastest control rate, Hz (the robot runs at 10 Hz; an infinite rate never advanced the clock)."""
MAX_TIME_LIMIT_S = 7 * 86_400.0
"""Longest mission time limit, clock seconds (a week)."""

SPEEDS_HELP = (
    "simulated speed: '1x', '10x', any 'Nx' for N in [0.01, 10000], or 'max' (as fast as the CPU goes)"
)
SPEED_RANGE = (0.01, 10_000.0)
"""Slowest and fastest paced speeds (1e-300x would never finish a tick; inf is 'max')."""


def parse_speed(text: str) -> float | None:
    """'10x' -> 10.0, 'max' -> None (no pacing). Raises ConfigError for anything else."""
    value = text.strip().lower()
    if value == "max":
        return None
    try:
        speed = float(value.removesuffix("x"))
    except ValueError:
        speed = float("nan")
    if not SPEED_RANGE[0] <= speed <= SPEED_RANGE[1]:
        raise ConfigError(f"Expected `speed` to be {SPEEDS_HELP}, actually: {text!r}")
    return speed


def parse_serotonin(text: str) -> float | str:
    """'low'/'high' stay names; a number in [0, 1] becomes a float."""
    if text in ("low", "high"):
        return text
    try:
        level = float(text)
    except ValueError:
        level = float("nan")
    if not 0.0 <= level <= 1.0:
        raise ConfigError(
            f"Expected `serotonin` to be 'low', 'high' or a number in [0, 1], actually: {text!r}"
        )
    return level


class RunSettings(BaseSettings):
    """Overrides for one run; None means "as the mission file says"."""

    model_config = SettingsConfigDict(
        env_prefix=ENV_PREFIX, env_nested_delimiter="__", extra="forbid", allow_inf_nan=False
    )

    world: str | None = Field(None, description="World name or folder (overrides the mission's).")
    serotonin: str | None = Field(None, description="low, high or a level in [0, 1].")
    seed: int = Field(0, ge=0, description="Seed of every random stream of the trial.")
    speed: str = Field("max", description=SPEEDS_HELP)
    driver: Literal["sim", "ioio", "mavlink"] = Field(
        "sim",
        description="Simulator, or the IOIO robot named by --port/--phone/--gps, or an ArduPilot vehicle "
        "at --port (see --hardware).",
    )
    hardware: Path | None = Field(
        None, description="Hardware file naming the robot's motors and sensor sources (a robot run)."
    )
    robot: Path | None = Field(
        None, description="The simulated robot's data file (robot.yaml's format); the simulator only."
    )
    live: bool = Field(True, description="Show the live tree view on a terminal.")
    out: Path | None = Field(None, description="Run folder (default: a new folder under runs/).")
    rate_hz: float | None = Field(
        None, gt=0.0, le=MAX_RATE_HZ, description="Control rate (overrides the mission's)."
    )
    time_limit_s: float | None = Field(
        None, gt=0.0, le=MAX_TIME_LIMIT_S, description="Mission time limit in clock seconds."
    )
    link_grace_s: float = Field(
        2.0,
        ge=0.0,
        le=3600.0,
        allow_inf_nan=False,
        description="Longest board link drop that pauses the mission.",
    )
    port: str | None = Field(
        None, description="Serial URL of the IOIO board (driver ioio) or the autopilot's (driver mavlink)."
    )
    phone: str | None = Field(None, description="HOST:PORT the phone bridge listens on (driver ioio).")
    phone_token: str | None = Field(None, description="Shared secret of the phone bridge (driver ioio).")
    gps: str | None = Field(
        None, description="NMEA GPS URL: a serial port or socket://host:port (driver ioio)."
    )

    @field_validator("speed")
    @classmethod
    def _speed_is_valid(cls, value: str) -> str:
        parse_speed(value)
        return value

    @field_validator("serotonin")
    @classmethod
    def _serotonin_is_valid(cls, value: str | None) -> str | None:
        if value is not None:
            parse_serotonin(value)
        return value


def unknown_variables(environ: Mapping[str, str]) -> list[str]:
    """One message per `BT_NAV_*` variable that names no setting, with the closest setting's name."""
    known = [ENV_PREFIX + name.upper() for name in RunSettings.model_fields]
    messages = []
    for name in sorted(environ):
        upper = name.upper()
        if upper.startswith(ENV_PREFIX) and upper not in known and upper not in OTHER_VARIABLES:
            hint = did_you_mean(upper, known)
            messages.append(f"environment variable {name} is not a bt-nav setting{hint}")
    return messages


def resolve_settings(**command_line: object) -> RunSettings:
    """Environment first, then the command line's options (those given, i.e. not None) on top.

    Unknown `BT_NAV_*` variables are logged as warnings (a misspelt one would otherwise do nothing).
    """
    for message in unknown_variables(os.environ):
        log.warning("%s; ignored", message)
    given = {key: value for key, value in command_line.items() if value is not None}
    try:
        return RunSettings(**given)  # type: ignore[arg-type]
    except ValidationError as error:
        raise ConfigError.from_validation(error, "run settings") from None

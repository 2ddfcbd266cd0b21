"""Settings of an ArduPilot vehicle over MAVLink: its link, RC channels, timeouts and message rates.

`MavlinkOptions` holds everything but the address (a hardware file's `motors: {mavlink: URL, ...}` takes
these fields beside the URL); `MavlinkConfig` adds the address. Addresses use pymavlink's connection
strings, restricted to the forms that are a live link to a vehicle: `tcp:HOST:PORT` (ArduPilot SITL's
`tcp:127.0.0.1:5760`, a WiFi telemetry bridge), `udpin:HOST:PORT` (listen, as for a vehicle or
MAVProxy sending to 14550), `udpout:HOST:PORT` (send first), or a serial device path (`/dev/ttyACM0`,
`/dev/serial/by-id/...`, `COM3`) opened at `baud`.
"""

from __future__ import annotations

import re
from typing import Literal, NamedTuple, cast

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

NETWORK_URL = re.compile(r"^(?P<kind>tcp|udpin|udpout):(?P<host>[^:\s]+):(?P<port>\d{1,5})$")
"""`tcp:`, `udpin:` or `udpout:` + host + port, as pymavlink writes them."""
_WINDOWS_PORT = re.compile(r"^COM\d+$", re.IGNORECASE)
MAX_RATE_HZ = 50.0
"""The fastest rate requested of a message (ArduPilot's main loop on most boards runs at 50 Hz)."""


class Address(NamedTuple):
    """A parsed connection string: `tcp`/`udpin`/`udpout` with host and port, or `serial` and a path."""

    kind: Literal["tcp", "udpin", "udpout", "serial"]
    host: str
    port: int


def parse_url(url: str) -> Address:
    """Split a connection string into its kind, host (or serial path) and port (0 for serial).

    Raises:
        ValueError: Naming the accepted forms, for any other string.
    """
    match = NETWORK_URL.match(url)
    if match is not None:
        port = int(match["port"])
        if not 0 < port <= 65535:
            raise ValueError(f"Expected a port in 1..65535, actually: {url!r}")
        kind = cast(Literal["tcp", "udpin", "udpout"], match["kind"])
        return Address(kind, match["host"], port)
    if url.startswith("/") or _WINDOWS_PORT.match(url):
        return Address("serial", url, 0)
    raise ValueError(
        f"Expected tcp:HOST:PORT, udpin:HOST:PORT, udpout:HOST:PORT or a serial device, actually: {url!r}"
    )


class MavlinkOptions(BaseModel):
    """How bt_nav drives an ArduPilot vehicle, without its address; defaults suit ArduPilot Rover's."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    baud: int = Field(57600, gt=0, description="Serial baud rate (SERIALn_BAUD; ignored by network links).")
    steering_channel: int = Field(1, ge=1, le=18, description="RC input channel of steering (RCMAP_ROLL).")
    throttle_channel: int = Field(
        3, ge=1, le=18, description="RC input channel of throttle (RCMAP_THROTTLE)."
    )
    source_system: int = Field(
        255,
        ge=1,
        le=255,
        description="bt_nav's MAVLink system id: the vehicle's SYSID_MYGCS (MAV_GCS_SYSID).",
    )
    source_component: int = Field(190, ge=1, le=255, description="bt_nav's component id (190: a GCS).")
    heartbeat_timeout_s: float = Field(
        1.5,
        gt=0,
        le=30,
        description="No vehicle HEARTBEAT this long: link down (ArduPilot sends 1 a second).",
    )
    connect_timeout_s: float = Field(
        10.0, gt=0, le=120, description="Wait this long for the first HEARTBEAT."
    )
    command_timeout_s: float = Field(1.0, gt=0, le=30, description="Wait this long for each COMMAND_ACK.")
    command_attempts: int = Field(3, ge=1, le=10, description="Send a command this often before giving up.")
    on_exit: Literal["disarm", "hold"] = Field(
        "disarm", description="Last command on close: disarm, or HOLD mode."
    )
    rearm_after_link_drop: bool = Field(
        True, description="Arm again when the vehicle comes back from a link drop disarmed (by a failsafe)."
    )
    missing_rangefinders_clear: bool = Field(
        False,
        description="A rangefinder not heard from lately reads as clear (else: no sonar reading at all).",
    )
    stale_after_s: float = Field(
        1.0, gt=0, le=30, description="A heading, rangefinder or GPS status older than this is dropped."
    )
    position_rate_hz: float = Field(10.0, gt=0, le=MAX_RATE_HZ, description="GLOBAL_POSITION_INT rate.")
    gps_raw_rate_hz: float = Field(5.0, gt=0, le=MAX_RATE_HZ, description="GPS_RAW_INT (fix type) rate.")
    vfr_hud_rate_hz: float = Field(4.0, gt=0, le=MAX_RATE_HZ, description="VFR_HUD rate.")
    attitude_rate_hz: float = Field(10.0, gt=0, le=MAX_RATE_HZ, description="ATTITUDE rate.")
    rangefinder_rate_hz: float = Field(10.0, gt=0, le=MAX_RATE_HZ, description="DISTANCE_SENSOR rate.")
    rc_channels_rate_hz: float = Field(2.0, gt=0, le=MAX_RATE_HZ, description="RC_CHANNELS (override echo).")
    reconnect_interval_s: float = Field(0.5, gt=0, le=30, description="Retry period of a lost link.")

    @model_validator(mode="after")
    def _consistent(self) -> MavlinkOptions:
        if self.steering_channel == self.throttle_channel:
            raise ValueError(
                f"Expected different steering and throttle channels, both are {self.throttle_channel}"
            )
        for name in ("gps_raw_rate_hz", "attitude_rate_hz", "rangefinder_rate_hz"):
            rate_hz: float = getattr(self, name)
            if self.stale_after_s * rate_hz < 2.0:
                raise ValueError(
                    f"Expected stale_after_s ({self.stale_after_s} s) to cover two periods of {name} "
                    f"({rate_hz} Hz): raise the rate or stale_after_s"
                )
        return self


class MavlinkConfig(MavlinkOptions):
    """An ArduPilot vehicle's address and how bt_nav drives it."""

    url: str = Field(description="tcp:HOST:PORT, udpin:HOST:PORT, udpout:HOST:PORT or a serial device path.")

    @field_validator("url")
    @classmethod
    def _known_form(cls, url: str) -> str:
        parse_url(url)
        return url

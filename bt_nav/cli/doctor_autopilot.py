"""`bt-nav doctor` on an ArduPilot autopilot: identity, mode and arming, rangefinders, an override round trip.

The vehicle is armed in MANUAL as a mission would arm it (so its pre-arm checks run and a refusal is
printed with the autopilot's reason), sent neutral RC overrides that must come back in RC_CHANNELS, and
on every way out left with the overrides released and disarmed (or in HOLD, as configured).
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from typing import TYPE_CHECKING

import typer

from bt_nav.blackboard.command import PULSE_NEUTRAL_US
from bt_nav.cli.doctor import first_reading
from bt_nav.errors import ArmingRefused, DriverError

if TYPE_CHECKING:
    from bt_nav.drivers.mavlink_vehicle import MavlinkVehicle

_POLL_S = 0.02


@contextlib.contextmanager
def checked_autopilot(vehicle: MavlinkVehicle, timeout_s: float) -> Iterator[MavlinkVehicle]:
    """Open and check the vehicle, hand it over for the sensor checks, and close it whatever happens.

    Raises:
        typer.Exit: With code 1 when the vehicle cannot be reached, refuses to arm, or does not echo the
            override within `timeout_s`.
    """
    try:
        info = vehicle.open()
        typer.echo(
            f"autopilot on {info.url}: {info.autopilot} {info.vehicle_type}, firmware {info.firmware}, "
            f"system {info.system_id}"
        )
        armed = first_reading(lambda: True if vehicle.armed else None, timeout_s)  # once a HEARTBEAT says so
        state = "armed" if armed else f"arming accepted, but no HEARTBEAT said armed within {timeout_s:g} s"
        typer.echo(f"mode {vehicle.mode}, {state}: arming checks passed")
        _rangefinders(vehicle, timeout_s)
        _override_round_trip(vehicle, timeout_s)
        yield vehicle
    except ArmingRefused as refusal:
        typer.echo(f"arming refused: {refusal}", err=True)
        raise typer.Exit(code=1) from None
    except DriverError as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(code=1) from None
    finally:
        vehicle.close()
    typer.echo(f"overrides released; vehicle {vehicle.handed_back or 'not taken over'}")


def _rangefinders(vehicle: MavlinkVehicle, timeout_s: float) -> None:
    sonar = first_reading(vehicle.latest_sonar, timeout_s)
    if sonar is None:
        typer.echo(f"rangefinders: not all of forward-left, forward, forward-right within {timeout_s:g} s")
        return
    ranges = (sonar.left_m, sonar.centre_m, sonar.right_m)
    typer.echo("rangefinders (m): left {}, centre {}, right {}".format(*(f"{r:.2f}" for r in ranges)))


def _override_round_trip(vehicle: MavlinkVehicle, timeout_s: float) -> None:
    """Send neutral overrides and wait for RC_CHANNELS to show them on the configured channels."""
    pause = threading.Event()
    steering, throttle = vehicle.config.steering_channel, vehicle.config.throttle_channel
    waited_s = 0.0
    while waited_s <= timeout_s:
        vehicle.set_pulses(PULSE_NEUTRAL_US, PULSE_NEUTRAL_US)
        echo = (vehicle.rc_input_us(throttle), vehicle.rc_input_us(steering))
        if echo == (PULSE_NEUTRAL_US, PULSE_NEUTRAL_US):
            typer.echo(
                f"override: throttle ch{throttle} {echo[0]} µs, steering ch{steering} {echo[1]} µs, "
                f"read back from RC_CHANNELS after {1000 * waited_s:.0f} ms"
            )
            return
        pause.wait(_POLL_S)
        waited_s += _POLL_S
    raise DriverError(
        f"{vehicle.config.url}: neutral overrides not echoed in RC_CHANNELS within {timeout_s:g} s "
        "(check SYSID_MYGCS and RC_OVERRIDE_TIME)"
    )

"""`bt-nav mavlink-sim --port PORT`: play an ArduPilot Rover over MAVLink from the simulator.

A simulated robot in a sim world drives on the servo outputs of a fake ArduPilot Rover
(`bt_nav.testing.fake_ardupilot`) served on `tcp:127.0.0.1:PORT`, as ArduPilot SITL serves its
`tcp:5760`; the robot's GPS, compass (true heading) and sonars become its telemetry. Pointing
`bt-nav run --driver mavlink --port tcp:127.0.0.1:PORT` at it runs the MAVLink vehicle path without a
vehicle; Mission Planner, QGroundControl or MAVProxy can connect to the same port to watch.
"""

from __future__ import annotations

import logging
import threading
from typing import Annotated

import typer

from bt_nav.cli.sim_options import DurationOption, RateOption, RouteOption, SeedOption, WorldOption

WATCH_RATES_HZ = {
    "GLOBAL_POSITION_INT": 4.0,
    "GPS_RAW_INT": 2.0,
    "VFR_HUD": 4.0,
    "ATTITUDE": 4.0,
    "DISTANCE_SENSOR": 2.0,
    "SERVO_OUTPUT_RAW": 2.0,
    "RC_CHANNELS": 2.0,
}
"""What it streams before anyone sets an interval, so a ground station that only listens sees the robot."""
REFUSAL = "Throttle below failsafe"
"""The PreArm reason given with --refuse-arming (one of ArduPilot's arming checks)."""


def mavlink_sim(
    port: Annotated[
        int, typer.Option(min=0, max=65535, help="TCP port on 127.0.0.1 to serve (0: a free one, printed).")
    ],
    world: WorldOption = "encinitas",
    route: RouteOption = None,
    seed: SeedOption = 0,
    rate_hz: RateOption = 20.0,
    duration_s: DurationOption = None,
    refuse_arming: Annotated[
        bool, typer.Option(help=f"Refuse to arm (PreArm: {REFUSAL}), to try the refusal path.")
    ] = False,
) -> None:
    """Play an ArduPilot Rover from the simulator: a sim robot driven over MAVLink, on a local TCP port."""
    from bt_nav.clock import WallClock
    from bt_nav.drivers.sim import SimDriver
    from bt_nav.testing.fake_ardupilot import FakeArduPilotRover
    from bt_nav.testing.fake_ardupilot_body import SimulatorBody
    from bt_nav.testing.fake_ardupilot_model import RoverAutopilot

    simulation = SimDriver.for_world(world, route, seed=seed).simulation
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    sim = SimDriver(simulation, WallClock())  # started once the world is loaded: time 0 is the first step
    rover = RoverAutopilot(
        SimulatorBody(sim), refuse_arming=REFUSAL if refuse_arming else None,
        default_rates_hz=WATCH_RATES_HZ, step_hz=rate_hz,
    )  # fmt: skip
    fake = FakeArduPilotRover(rover, port=port)
    url = fake.start()
    start = f"robot at the start of {simulation.route_name!r} in {world!r}"
    typer.echo(f"mavlink-sim: ArduPilot Rover on {url}, {start}")
    typer.echo(f"run: bt-nav run MISSION.yaml --driver mavlink --port {url}")
    try:
        threading.Event().wait(duration_s)  # the fake's thread does the work; this one waits for Ctrl-C
    finally:
        fake.stop()
    overrides, state = len(fake.received("RC_CHANNELS_OVERRIDE")), "armed" if rover.armed else "disarmed"
    typer.echo(f"mavlink-sim: {overrides} RC overrides received; vehicle {state}")


def register(app: typer.Typer) -> None:
    """Add `mavlink-sim` to the app."""
    app.command("mavlink-sim")(mavlink_sim)

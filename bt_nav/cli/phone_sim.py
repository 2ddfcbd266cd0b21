"""`bt-nav phone-sim --port PORT --token TOKEN`: play the robot's phone from the simulator.

A simulated robot in a sim world drives on the pulses of a simulated IOIO board (served on a
pseudo-terminal), and its GPS fixes and magnetic compass go to a phone bridge over the bridge
protocol (docs/phone_protocol.md). Pointing `bt-nav run --driver ioio` at both runs the whole robot
path (IOIO client, phone bridge, robot driver) with neither a phone nor a robot.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Annotated

import typer

from bt_nav.cli.sim_options import DurationOption, RateOption, RouteOption, SeedOption, WorldOption

if TYPE_CHECKING:
    from bt_nav.clock import Clock
    from bt_nav.drivers.ioio import IoioConfig
    from bt_nav.drivers.sim import SimDriver
    from bt_nav.testing.fake_ioio import FakeIoioBoard
    from bt_nav.testing.fake_phone import FakeBridgePhone

log = logging.getLogger(__name__)

RECONNECT_S = 0.5
"""Pause between tries to reach the bridge."""


class SimulatedPhone:
    """Streams a simulated robot's fresh GPS fixes and compass headings to a phone bridge.

    Each `step()` moves the robot to the clock's time on the board's current pulses, feeds its sonar
    ranges to the board, and sends what the phone would have measured since the last step,
    (re)connecting to the bridge whenever it is not connected.

    Args:
        address: The bridge's (host, port).
        token: The bridge's shared secret.
        sim: The simulated robot and world (on `clock`).
        board: The simulated IOIO board whose pulses drive the robot.
        config: Pin assignment of the board.
        clock: Time of steps and reconnects.
    """

    def __init__(
        self,
        address: tuple[str, int],
        token: str,
        sim: SimDriver,
        board: FakeIoioBoard,
        config: IoioConfig,
        clock: Clock,
    ) -> None:
        self._address = address
        self._token = token
        self.sim = sim
        self._board = board
        self._config = config
        self._clock = clock
        self._phone: FakeBridgePhone | None = None
        self._next_try_s = clock.now()
        self._waiting = False  # whether "waiting for the bridge" was said since the last connection
        self._last_heading_s: float | None = None
        self.sent_fixes = 0
        self.sent_headings = 0

    @property
    def connected(self) -> bool:
        """True while a connection to the bridge is open."""
        return self._phone is not None

    def step(self) -> None:
        """Advance the robot to now and send its fresh readings."""
        from bt_nav.testing.sim_rig import step_on_board

        snapshot = step_on_board(self.sim, self._board, self._config)
        phone = self._connection()
        if phone is None:
            return
        try:
            if snapshot.gps is not None and snapshot.gps.fresh:
                phone.send_gps(snapshot.gps.lat_deg, snapshot.gps.lon_deg, snapshot.gps.accuracy_m)
                self.sent_fixes += 1
            heading = snapshot.heading
            if heading is not None and heading.time_s != self._last_heading_s:
                phone.send_heading(heading.magnetic_deg)
                self._last_heading_s = heading.time_s
                self.sent_headings += 1
        except OSError as error:
            log.warning("phone-sim: the bridge at %s:%d hung up (%s); reconnecting", *self._address, error)
            self.close()

    def run(self, rate_hz: float, duration_s: float | None = None) -> None:
        """Step at `rate_hz` until `duration_s` clock seconds have passed (None: until interrupted)."""
        start_s = next_s = self._clock.now()
        while duration_s is None or self._clock.now() - start_s < duration_s:
            self.step()
            next_s += 1.0 / rate_hz
            self._clock.sleep_until(next_s)

    def close(self) -> None:
        """Close the connection to the bridge (the next step reconnects)."""
        phone, self._phone = self._phone, None
        if phone is not None:
            phone.close()

    def _connection(self) -> FakeBridgePhone | None:
        from bt_nav.testing.fake_phone import FakeBridgePhone

        now = self._clock.now()
        if self._phone is None and now >= self._next_try_s:
            try:
                self._phone = FakeBridgePhone(self._address, self._token)
                log.info("phone-sim: connected to the bridge at %s:%d", *self._address)
                self._waiting = False
            except OSError as error:
                if not self._waiting:
                    log.info("phone-sim: waiting for the bridge at %s:%d (%s)", *self._address, error)
                    self._waiting = True
                self._next_try_s = now + RECONNECT_S
        return self._phone


def phone_sim(
    port: Annotated[
        int, typer.Option(min=1, max=65535, help="The bridge's TCP port (run --phone HOST:PORT).")
    ],
    token: Annotated[str, typer.Option(help="The bridge's shared secret (run --phone-token).")],
    host: Annotated[str, typer.Option(help="The bridge's address.")] = "127.0.0.1",
    world: WorldOption = "encinitas",
    route: RouteOption = None,
    seed: SeedOption = 0,
    rate_hz: RateOption = 20.0,
    duration_s: DurationOption = None,
) -> None:
    """Play the phone from the simulator: a sim robot's GPS and compass, driven by a simulated IOIO board."""
    from bt_nav.clock import WallClock
    from bt_nav.drivers.ioio import IoioConfig
    from bt_nav.drivers.phone import MAX_TOKEN_BYTES, MIN_TOKEN_BYTES
    from bt_nav.drivers.sim import SimDriver
    from bt_nav.errors import ConfigError
    from bt_nav.testing.fake_ioio import FakeIoioBoard

    if not MIN_TOKEN_BYTES <= len(token.encode("utf-8")) <= MAX_TOKEN_BYTES:
        raise ConfigError(f"Expected --token of {MIN_TOKEN_BYTES}..{MAX_TOKEN_BYTES} bytes, actually: "
                          f"{len(token.encode('utf-8'))}")  # fmt: skip
    simulation = SimDriver.for_world(world, route, seed=seed).simulation
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # connects and hang-ups, as they happen
    clock = WallClock()  # started once the world is loaded: the robot's time 0 is the first step
    sim = SimDriver(simulation, clock)
    board = FakeIoioBoard()
    board_port = board.start()
    config = IoioConfig(url=board_port)
    phone = SimulatedPhone((host, port), token, sim, board, config, clock)
    typer.echo(f"phone-sim: robot at the start of {sim.simulation.route_name!r} in {world!r}; "
               f"simulated IOIO board on {board_port}")  # fmt: skip
    typer.echo(f"run: bt-nav run MISSION.yaml --driver ioio --port {board_port} "
               f"--phone {host}:{port} --phone-token TOKEN")  # fmt: skip
    try:
        phone.run(rate_hz, duration_s)
    finally:
        phone.close()
        board.stop()
    typer.echo(f"phone-sim: sent {phone.sent_fixes} fixes and {phone.sent_headings} headings")


def register(app: typer.Typer) -> None:
    """Add `phone-sim` to the app."""
    app.command("phone-sim")(phone_sim)

"""IOIO-OTG client over pyserial: RC pulses out, sonar voltages in, and a failsafe watchdog.

The port is picked by URL (`/dev/ttyACM0`, `/dev/rfcomm0`, `socket://host:port`, a fake board's
pty). `IoioBoard` only wires three parts: a pyserial `ReaderThread` (`BoardReader`, which also ends
on an `OSError` from the port) whose `BoardFraming` protocol turns the port's bytes into board
messages, a timer thread (the watchdog's clock), and the pure `ioio_session.IoioSession` that
decides everything: each event goes through it under one lock and its actions (send, log, reopen the
port, answer a waiting caller) are performed in order. So the link's guarantees are the session's:
`set_pulses` raises `LinkDown` at once while the link is down, setup runs again on every new session,
a lost port is reopened, the outputs go neutral half a second after the last command, every stop is
logged before its neutral pulses leave, and `commanded_us` is always what the board was last told.
"""

from __future__ import annotations

import itertools
import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType

import serial
import serial.threaded

from bt_nav.clock import Clock, WallClock
from bt_nav.drivers import ioio_events as ev
from bt_nav.drivers import ioio_messages as msg
from bt_nav.drivers.ioio_config import IoioConfig
from bt_nav.drivers.ioio_events import BoardIds, LinkState
from bt_nav.drivers.ioio_protocol import ADC_MAX
from bt_nav.drivers.ioio_session import IoioSession
from bt_nav.errors import DriverError, DriverTimeout, LinkDown

__all__ = ["BoardFraming", "BoardIds", "BoardReader", "IoioBoard", "IoioConfig", "LinkState", "SonarInches"]

log = logging.getLogger(__name__)

_SERIAL_ERRORS = (serial.SerialException, OSError, ValueError)


@dataclass(frozen=True, slots=True)
class SonarInches:
    """The latest sonar ranges in inches.

    Args:
        left_in: Left sonar range.
        centre_in: Centre sonar range.
        right_in: Right sonar range.
        time_s: Clock time the report arrived, in seconds.
    """

    left_in: float
    centre_in: float
    right_in: float
    time_s: float


class BoardFraming(serial.threaded.Protocol):  # type: ignore[misc]  # pyserial ships no types
    """`ioio_messages.BoardMessageParser` as a `serial.threaded.Protocol`, fed by a `ReaderThread`.

    Args:
        port: Name of the link, for fault messages.
        on_received: Called from the reader thread with what each chunk of bytes completed.
        on_lost: Called once when the reader stops, with the error that stopped it (None: stopped).
    """

    def __init__(
        self,
        port: str,
        on_received: Callable[[list[msg.Received]], None],
        on_lost: Callable[[BaseException | None], None],
    ) -> None:
        self._parser = msg.BoardMessageParser(port)
        self._on_received = on_received
        self._on_lost = on_lost

    def data_received(self, data: bytes) -> None:
        """Frame `data` and hand on what it completed; never raises, so the reader never stops here."""
        received = self._parser.feed(data)
        if received:
            self._on_received(received)

    def connection_lost(self, exc: BaseException | None) -> None:
        """The reader stopped: hand on why."""
        self._on_lost(exc)


class BoardReader(serial.threaded.ReaderThread):  # type: ignore[misc]  # pyserial ships no types
    """pyserial's `ReaderThread`, which also ends as on a lost port when the port raises `OSError`.

    pyserial's loop catches only `SerialException`, but a pty whose board end closed fails
    `in_waiting` with a bare `OSError` (EIO): the thread would die without `connection_lost`, so the
    session would never hear of the loss (a closing host then waits out its SOFT_CLOSE timeout).
    """

    protocol: BoardFraming | None

    def run(self) -> None:
        """Read until the port fails or the reader is stopped; an `OSError` ends it as a lost port."""
        try:
            super().run()
        except OSError as error:  # raised from the port, outside pyserial's handler: finish as it does
            self.alive = False
            protocol, self.protocol = self.protocol, None
            if protocol is not None:
                protocol.connection_lost(error)


class IoioBoard:
    """An IOIO board driving RC servos (throttle, steering, pan, tilt) and reading three sonars.

    Use `open()` (or `with IoioBoard(cfg) as board:`), then `set_pulses()` at least every
    `watchdog_timeout_s`, read `sonar_inches()`, and `close()` at the end (it leaves neutral).

    Args:
        config: Port, pin map, pulses and timeouts.
        clock: Source of time for the watchdog and time stamps (default `WallClock`).
    """

    def __init__(self, config: IoioConfig, clock: Clock | None = None) -> None:
        self._config = config
        self._clock: Clock = clock if clock is not None else WallClock()
        self._session = IoioSession(config)
        self._changed = threading.Condition()  # re-entrant; guards the session, notified after every event
        self._reader: serial.threaded.ReaderThread | None = None
        self._generation = 0  # of the current reader: events from older ones are ignored
        self._tokens = itertools.count()
        self._waiting: set[int] = set()  # tokens of requests awaiting their answer
        self._answered: set[int] = set()
        self._opening = False
        self._open_failure: DriverError | None = None
        self._stop_timer = threading.Event()
        self._timer: threading.Thread | None = None

    @property
    def port(self) -> str:
        """The URL of the board's port."""
        return self._config.url

    @property
    def state(self) -> LinkState:
        """The link's current state (once the actions of its change are done)."""
        with self._changed:
            return self._session.state

    @property
    def ids(self) -> BoardIds | None:
        """The board's versions from the latest handshake."""
        with self._changed:
            return self._session.ids

    @property
    def commanded_us(self) -> tuple[int, int]:
        """The (throttle, steering) pulses the board was last told, in µs (neutral after a reset)."""
        with self._changed:
            return self._session.commanded

    def open(self) -> BoardIds:
        """Open the port, run the handshake and setup, start the watchdog.

        Returns:
            The board's versions.

        Raises:
            DriverError: If the port cannot be opened or the firmware lacks the interface.
            DriverTimeout: If the board does not greet or answer in time.
        """
        port = self._open_port()
        self._opening, self._open_failure = True, None
        self._attach(port)
        self._stop_timer.clear()
        self._timer = threading.Thread(target=self._run_timer, name=f"ioio-timer {self.port}", daemon=True)
        self._timer.start()
        with self._changed:
            settled = (LinkState.READY, LinkState.LOST)
            self._changed.wait_for(lambda: self.state in settled or self._open_failure is not None)
            self._opening = False
            failure = self._open_failure
            if failure is None and self.state is not LinkState.READY:
                failure = LinkDown(f"{self.port}: link lost during setup")
        if failure is not None:
            self._shut_down()
            raise failure
        assert self.ids is not None  # READY follows a greeting
        return self.ids

    def set_pulses(self, throttle_us: int, steering_us: int) -> None:
        """Command throttle and steering pulses (clamped to [1000, 2000] µs); feeds the watchdog.

        Args:
            throttle_us: Throttle pulse width in microseconds (1500 stops).
            steering_us: Steering pulse width in microseconds (1500 is straight).

        Raises:
            LinkDown: If the link is down or being set up again (not ready within `ready_timeout_s`),
                or the write fails; the board's outputs are stopped then.
            DriverError: If the board was closed.
        """
        with self._changed:
            settled = (LinkState.READY, LinkState.CLOSED)
            self._changed.wait_for(lambda: self.state in settled, timeout=self._config.ready_timeout_s)
            self._handle(ev.Command(throttle_us, steering_us), raise_write_errors=True)

    def neutral(self, reason: str) -> None:
        """Put throttle and steering at neutral now (if the link is up) and log a stop; never raises.

        Args:
            reason: Why, for the log.
        """
        with self._changed:
            self._handle(ev.Neutral(reason))

    def sonar_inches(self) -> SonarInches | None:
        """The latest left, centre and right sonar ranges, or None before the first report."""
        cfg = self._config
        analog, time_s = self._session.analog, self._session.analog_time_s
        values = [analog.get(pin) for pin in (cfg.sonar_left_pin, cfg.sonar_centre_pin, cfg.sonar_right_pin)]
        if time_s is None or any(v is None for v in values):
            return None
        left, centre, right = (
            v * cfg.adc_reference_v / ADC_MAX / cfg.volts_per_inch for v in values if v is not None
        )
        return SonarInches(left, centre, right, time_s)

    def sync(self) -> float:
        """Round-trip a SYNC to prove the board is alive and has handled all earlier commands.

        Returns:
            The round-trip time in seconds.

        Raises:
            DriverTimeout: If the echo does not come back within `request_timeout_s`.
            LinkDown: If the link is down.
        """
        start = self._clock.now()
        self._request("SYNC", ev.Sync)
        return self._clock.now() - start

    def soft_close(self) -> None:
        """Put outputs at neutral, then ask the board to close the connection (SOFT_CLOSE).

        Raises:
            DriverTimeout: If the board does not answer within `request_timeout_s`.
            LinkDown: If the link is not ready.
        """
        self._request("SOFT_CLOSE", lambda token: ev.SoftClose(token, closing=False))

    def close(self) -> None:
        """Command neutral, soft-close the board, stop the threads and release the port."""
        if self.state is LinkState.CLOSED and self._reader is None:
            return
        try:
            self._request("SOFT_CLOSE", lambda token: ev.SoftClose(token, closing=True))
        except DriverError as error:
            log.warning("%s: soft close failed: %s", self.port, error)
        self._shut_down()

    def __enter__(self) -> IoioBoard:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # --- the session's actions ---------------------------------------------------------------

    def _handle(self, event: ev.Event, raise_write_errors: bool = False) -> list[ev.Action]:
        """Run `event` and what follows from it through the session and perform the actions (lock held)."""
        events: list[ev.Event] = [event]
        done: list[ev.Action] = []
        refusal: DriverError | None = None
        write_error: Exception | None = None
        while events:
            for action in self._session.handle(events.pop(0), self._clock.now()):
                done.append(action)
                match action:
                    case ev.Send(data) if write_error is None:
                        write_error = self._write(data)
                        if write_error is not None:
                            events.append(ev.PortLost(f"write failed: {write_error}"))
                    case ev.Log(level, message):
                        log.log(level, "%s", message)
                    case ev.Answered(token) if token in self._waiting:
                        self._answered.add(token)
                    case ev.Refused(error):
                        refusal = error
                    case ev.SetupFailed(error):
                        self._setup_failed(error)
                    case ev.StateChanged(state):
                        log.debug("%s: link %s", self.port, state.value)
        self._changed.notify_all()
        if refusal is not None:
            raise refusal
        if write_error is not None and raise_write_errors:
            raise LinkDown(f"{self.port}: write failed: {write_error}") from write_error
        return done

    def _write(self, data: bytes) -> Exception | None:
        """Write `data` to the current port; return the error instead of raising it."""
        try:
            if self._reader is None:
                raise serial.SerialException("not connected")
            self._reader.write(data)
        except (serial.SerialException, OSError) as error:
            return error
        return None

    def _setup_failed(self, error: DriverError) -> None:
        if self._opening:
            self._open_failure = self._open_failure or error
        else:
            log.error("%s: setup failed: %s", self.port, error)

    def _request(self, name: str, event: Callable[[int], ev.Event]) -> None:
        token = next(self._tokens)
        timeout = self._config.request_timeout_s
        with self._changed:
            self._waiting.add(token)
            try:
                self._handle(event(token), raise_write_errors=True)
                if not self._changed.wait_for(lambda: token in self._answered, timeout=timeout):
                    raise DriverTimeout(f"{self.port}: no answer to {name} within {timeout} s")
            finally:
                self._waiting.discard(token)  # a late answer is dropped
                self._answered.discard(token)

    # --- the port and the timer --------------------------------------------------------------

    def _open_port(self) -> serial.SerialBase:
        try:
            return serial.serial_for_url(self.port, baudrate=self._config.baudrate)
        except _SERIAL_ERRORS as error:
            raise DriverError(f"{self.port}: cannot open the port: {error}") from error

    def _attach(self, port: serial.SerialBase) -> None:
        """Make `port` the current link: a new reader, whose events reach the session."""
        with self._changed:
            self._generation += 1
            generation = self._generation

            def framing() -> BoardFraming:
                return BoardFraming(
                    self.port,
                    lambda items: self._received(generation, items),
                    lambda exc: self._lost(generation, exc),
                )

            self._reader = BoardReader(port, framing)
            self._reader.name = f"ioio-reader {self.port}"
            self._handle(ev.PortOpened())
        self._reader.start()

    def _detach(self) -> None:
        """Retire the current reader (its late events are ignored), stop it and close its port."""
        with self._changed:
            reader, self._reader = self._reader, None
            self._generation += 1
        if reader is not None:
            try:
                reader.close()
            except _SERIAL_ERRORS as error:
                log.debug("%s: close failed: %s", self.port, error)

    def _received(self, generation: int, items: list[msg.Received]) -> None:
        with self._changed:
            if generation == self._generation:
                for item in items:
                    self._handle(ev.Received(item))

    def _lost(self, generation: int, error: BaseException | None) -> None:
        with self._changed:
            if generation == self._generation:
                self._handle(ev.PortLost(str(error or "the reader stopped")))

    def _run_timer(self) -> None:
        tick_s = min(0.02, self._config.watchdog_timeout_s / 10)
        while not self._stop_timer.wait(tick_s):
            with self._changed:
                actions = self._handle(ev.Tick())
            if any(isinstance(action, ev.Reopen) for action in actions):
                self._reopen()

    def _reopen(self) -> None:
        self._detach()
        try:
            port = self._open_port()
        except DriverError as error:
            with self._changed:
                self._handle(ev.PortLost(str(error.__cause__)))
            return
        self._attach(port)

    def _shut_down(self) -> None:
        self._stop_timer.set()
        if self._timer is not None and self._timer is not threading.current_thread():
            self._timer.join()
        self._detach()
        with self._changed:
            self._handle(ev.Closed())

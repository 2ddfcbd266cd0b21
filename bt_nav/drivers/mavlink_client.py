"""A MAVLink ground-station client: the link, its reader thread, bt_nav's HEARTBEAT, and commands.

`MavlinkClient` knows the MAVLink microservices bt_nav uses, not what a Rover needs: a reader thread
decodes every byte into the `VehicleState`, sends the GCS HEARTBEAT at 1 Hz (ArduPilot's GCS failsafe
counts those from SYSID_MYGCS), and reopens a failed link every `reconnect_interval_s`. `command`
runs the command protocol: COMMAND_LONG, wait for the COMMAND_ACK addressed to bt_nav (an
IN_PROGRESS answer restarts the wait), resend with `confirmation` counting up, `command_attempts`
times. STATUSTEXT messages are logged (warnings and worse as warnings) and kept; each vehicle
HEARTBEAT goes to `on_heartbeat`, with whether the link was up before it, under the client's lock.
"""

from __future__ import annotations

import collections
import logging
import threading
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from bt_nav.clock import Clock, WallClock
from bt_nav.drivers import mavlink_messages as out
from bt_nav.drivers.mavlink_config import MavlinkConfig, parse_url
from bt_nav.drivers.mavlink_decoder import MavlinkDecoder, enum_name
from bt_nav.drivers.mavlink_link import MavlinkLink
from bt_nav.drivers.mavlink_state import CommandAck, FirmwareVersion, Heartbeat, StatusText, VehicleState
from bt_nav.errors import DriverError, DriverTimeout

log = logging.getLogger(__name__)
_wall = WallClock()
"""Wall time for the threads' own pacing (readings are stamped by the injected clock)."""

GCS_HEARTBEAT_S = 1.0
READ_WAIT_S = 0.05
"""The reader's longest wait for bytes: its pace for the GCS heartbeat and a lost link's retries."""
JOIN_S = 2.0
TEXTS_KEPT = 32

HeartbeatHandler = Callable[[Heartbeat, bool], None]
"""Called with each vehicle HEARTBEAT and whether the link was up before it (client lock held)."""


class MavlinkClient:
    """The link to one vehicle, as a ground station with bt_nav's system and component ids.

    Args:
        config: Address, ids, timeouts.
        clock: Time stamps of everything received.
        on_heartbeat: Called with each vehicle HEARTBEAT (see `HeartbeatHandler`).
    """

    def __init__(self, config: MavlinkConfig, clock: Clock, on_heartbeat: HeartbeatHandler) -> None:
        self.url = config.url
        self._config = config
        self._clock = clock
        self._on_heartbeat = on_heartbeat
        self.state = VehicleState(
            config.heartbeat_timeout_s, config.stale_after_s, config.missing_rangefinders_clear
        )
        self.changed = threading.Condition()
        """Guards `state` and everything received; notified after every batch of messages."""
        self.stopping = threading.Event()
        """Set by `stop()`: waiting commands give up; the reader goes on until `close()`."""
        self._closing = threading.Event()
        self._encoder = mavlink.MAVLink(
            None, srcSystem=config.source_system, srcComponent=config.source_component
        )
        self._send_lock = threading.Lock()
        self._command_lock = threading.Lock()  # one command in flight: ArduPilot answers them in turn
        self._link: MavlinkLink | None = None
        self._reader: threading.Thread | None = None
        self._acks: dict[int, CommandAck] = {}
        self._texts: collections.deque[tuple[float, StatusText]] = collections.deque(maxlen=TEXTS_KEPT)
        self.firmware: str | None = None

    @property
    def target(self) -> tuple[int, int]:
        """The vehicle's (system, component) ids; (0, 0), "everyone", before its first HEARTBEAT."""
        target = self.state.target
        return target if target is not None else (0, 0)

    def connect(self) -> Heartbeat:
        """Open the link, start the reader, wait for the vehicle's first HEARTBEAT.

        Raises:
            DriverError: Naming the address, if it cannot be opened.
            DriverTimeout: If no vehicle HEARTBEAT comes within `connect_timeout_s`.
        """
        self._link = self._open()
        self._reader = threading.Thread(target=self._read_loop, name=f"mavlink {self.url}", daemon=True)
        self._reader.start()
        timeout_s = self._config.connect_timeout_s
        with self.changed:
            if not self.changed.wait_for(lambda: self.state.heartbeat is not None, timeout_s):
                raise DriverTimeout(f"{self.url}: no HEARTBEAT from a vehicle within {timeout_s} s")
            beat = self.state.heartbeat
            assert beat is not None
            return beat

    def texts_since(self, time_s: float) -> list[str]:
        """The STATUSTEXTs received at or after a clock time, oldest first (call with `changed` held)."""
        return [text.text for received_s, text in self._texts if received_s >= time_s]

    def send(self, message: Any) -> bool:
        """Frame and write one message; False (and the link dropped, to be reopened) if it cannot leave."""
        with self._send_lock:
            link = self._link
            if link is None:
                return False
            frame = message.pack(self._encoder)
            self._encoder.seq = (self._encoder.seq + 1) % 256
            try:
                link.write(frame)
            except OSError as error:
                self._drop(link, error)
                return False
        return True

    def command(self, command: int, *params: float, interruptible: bool = True) -> int:
        """Run one command to its COMMAND_ACK and return the MAV_RESULT.

        Args:
            command: MAV_CMD.
            *params: param1.. (the rest 0).
            interruptible: Give up (raising `DriverError`) once `stop()` began.

        Raises:
            DriverTimeout: If no final COMMAND_ACK came to any of `command_attempts` sends.
        """
        cfg = self._config
        with self._command_lock:
            for attempt in range(cfg.command_attempts):
                with self.changed:
                    self._acks.pop(command, None)
                self.send(out.command_long(self.target, command, attempt, *params))
                ack = self._await_ack(command, cfg.command_timeout_s, interruptible)
                if ack is not None:
                    return ack.result
        raise DriverTimeout(
            f"{self.url}: no COMMAND_ACK to {enum_name('MAV_CMD', command)} in {cfg.command_attempts} tries"
        )

    def _await_ack(self, command: int, timeout_s: float, interruptible: bool) -> CommandAck | None:
        """The final ACK to a command within `timeout_s`; each new IN_PROGRESS answer restarts the wait."""
        deadline, progress = _wall.now() + timeout_s, None
        with self.changed:
            while True:
                if interruptible and self.stopping.is_set():
                    raise DriverError(f"{self.url}: closed while waiting for {enum_name('MAV_CMD', command)}")
                ack = self._acks.get(command)
                if ack is not None and ack.result != mavlink.MAV_RESULT_IN_PROGRESS:
                    return ack
                if ack is not None and ack is not progress:
                    deadline, progress = _wall.now() + timeout_s, ack
                left = deadline - _wall.now()
                if left <= 0:
                    return None
                self.changed.wait(left)

    def stop(self) -> None:
        """Make waiting commands give up (see `command`); the link stays open for a last word."""
        self.stopping.set()
        with self.changed:
            self.changed.notify_all()

    def close(self) -> None:
        """Stop the reader and close the link (idempotent)."""
        self.stop()
        self._closing.set()
        if self._reader is not None:
            self._reader.join(JOIN_S)
        with self._send_lock, self.changed:
            link, self._link = self._link, None
        if link is not None:
            link.close()

    def _open(self) -> MavlinkLink:
        cfg = self._config
        return MavlinkLink(self.url, parse_url(self.url), cfg.baud, cfg.connect_timeout_s)

    def _drop(self, link: MavlinkLink, error: BaseException) -> None:
        with self.changed:
            if self._link is not link:
                return
            self._link = None
        link.close()
        log.warning("%s: link failed (%s); reopening", self.url, error)

    def _read_loop(self) -> None:
        """Receive and decode; send the GCS heartbeat at 1 Hz; reopen a failed link."""
        decoder = MavlinkDecoder()
        next_beat = next_open = 0.0
        while not self._closing.is_set():
            link = self._link
            if link is None:
                if _wall.now() < next_open:
                    self._closing.wait(READ_WAIT_S)
                elif self._reopen():
                    decoder = MavlinkDecoder()  # a fresh parser: no half frame from the old link
                else:
                    next_open = _wall.now() + self._config.reconnect_interval_s
                continue
            if _wall.now() >= next_beat:
                next_beat = _wall.now() + GCS_HEARTBEAT_S
                self.send(out.gcs_heartbeat())
            try:
                data = link.read(READ_WAIT_S)
            except (OSError, ValueError) as error:  # ValueError: its socket was closed under the select
                self._drop(link, error)
                continue
            if data:
                self._receive(decoder.feed(data))

    def _reopen(self) -> bool:
        try:
            link = self._open()
        except DriverError:
            return False
        with self._send_lock, self.changed:
            if self._closing.is_set():
                link.close()
                return False
            self._link = link
        log.info("%s: link reopened", self.url)
        return True

    def _receive(self, messages: list[Any]) -> None:
        with self.changed:
            now = self._clock.now()
            was_up = self.state.link_up(now)
            for message in messages:
                event = self.state.update(message, now)
                if isinstance(event, Heartbeat):
                    self._on_heartbeat(event, was_up)
                    was_up = True
                elif isinstance(event, CommandAck):
                    self._on_ack(event)
                elif isinstance(event, StatusText):
                    self._texts.append((now, event))
                    level = (
                        logging.WARNING if event.severity <= mavlink.MAV_SEVERITY_WARNING else logging.INFO
                    )
                    log.log(level, "%s: vehicle says: %s", self.url, event.text)
                elif isinstance(event, FirmwareVersion):
                    self.firmware = event.version
            self.changed.notify_all()

    def _on_ack(self, ack: CommandAck) -> None:
        """Keep an ACK addressed to bt_nav (or to nobody in particular: older firmware leaves it 0)."""
        cfg = self._config
        if ack.target_system in (0, cfg.source_system) and ack.target_component in (0, cfg.source_component):
            self._acks[ack.command] = ack

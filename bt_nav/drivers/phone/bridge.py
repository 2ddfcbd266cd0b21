"""The laptop's phone bridge: a TCP server that keeps the latest fix, heading and frame of one phone.

Built for hostile networks (docs/phone_protocol.md): one thread multiplexes every connection with
`selectors`, so idle or slow peers never delay another. A connection has `hello_timeout_s` for its
whole handshake and may send at most one maximal HELLO before it; at most `max_pending` connections
wait unauthenticated (the oldest is dropped for a newcomer). One authenticated session at a time:
the newest replaces the older, and a session silent for `silence_timeout_s` is closed. Values that
fail `field_problem` are rejected with a logged reason and never reach the robot. When the session
ends (closed, failed, silent, or the bridge closing) its fix, heading and frame are dropped at once,
so the robot stops in the next tick instead of driving on a held fix until it ages out; a newer
session that replaces it keeps them, since that phone carries on.
"""

from __future__ import annotations

import hmac
import logging
import selectors
import socket
import threading
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from bt_nav.blackboard.sensors import CameraFrame, GpsFix
from bt_nav.clock import Clock, WallClock
from bt_nav.drivers.phone.protocol import (
    DEFAULT_MAX_PAYLOAD_BYTES,
    HELLO_LIMIT_BYTES,
    MAX_TOKEN_BYTES,
    MIN_TOKEN_BYTES,
    BridgeGps,
    BridgeHeading,
    BridgeHello,
    BridgeMessage,
    BridgeParser,
    BridgeToken,
    field_problem,
)
from bt_nav.drivers.sources import CompassReading
from bt_nav.errors import DriverError

log = logging.getLogger(__name__)

_POLL_S = 0.05
"""How often the server thread checks deadlines and `close()` (wall seconds)."""
_ACCEPTS_PER_POLL = 64
"""Connections accepted per wake-up, so a flood of connects cannot starve established peers."""
_READ_BYTES = 65536


class PhoneBridgeConfig(BaseModel):
    """Where the bridge listens and what it accepts (times in seconds of the bridge's clock)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    token: BridgeToken = Field(
        description=f"Shared secret, {MIN_TOKEN_BYTES}..{MAX_TOKEN_BYTES} bytes of UTF-8."
    )
    host: str = Field("127.0.0.1", description="Bind address; loopback unless told otherwise.")
    port: int = Field(5760, ge=0, le=65535, description="TCP port (0 picks a free one).")
    max_payload_bytes: int = Field(DEFAULT_MAX_PAYLOAD_BYTES, gt=0, le=64 << 20)
    hello_timeout_s: float = Field(2.0, gt=0, le=60, description="Deadline for the whole handshake.")
    max_pending: int = Field(8, ge=1, le=1024, description="Unauthenticated connections held at once.")
    silence_timeout_s: float = Field(5.0, gt=0, le=3600, description="A session silent this long is closed.")
    stale_after_s: float = Field(2.0, gt=0, description="A fix older than this is not fresh.")


@dataclass(eq=False)
class _Peer:
    """One TCP connection and what the bridge knows about it."""

    sock: socket.socket
    name: str
    parser: BridgeParser
    opened_s: float
    last_s: float
    received: int = 0
    session: bool = False
    messages: int = 0
    rejected: int = 0
    last_problem: str | None = field(default=None, repr=False)


class PhoneBridge:
    """TCP server for the bridge protocol that keeps the latest GPS fix, heading and frame of a session.

    Headings are the phone's magnetic ones (`north="magnetic"`): the robot driver applies the
    declination, which needs the position.

    Args:
        config: Address, token and limits.
        clock: Time stamps, staleness and every deadline (default `WallClock`).

    Attributes:
        errors: Connections dropped for bad input: bad token, malformed data, handshake too slow or
            too long, or one unauthenticated connection too many.
        rejected: Well-framed messages whose values failed `field_problem`.
        sessions: Authenticated sessions started.
    """

    def __init__(self, config: PhoneBridgeConfig, clock: Clock | None = None) -> None:
        self._config = config
        self._clock: Clock = clock if clock is not None else WallClock()
        self._token = config.token.encode("utf-8")
        self._server: socket.socket | None = None
        self._selector = selectors.DefaultSelector()
        self._peers: list[_Peer] = []
        self._session: _Peer | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._gps: GpsFix | None = None
        self._heading: CompassReading | None = None
        self._camera: CameraFrame | None = None
        self.errors = 0
        self.rejected = 0
        self.sessions = 0

    @property
    def address(self) -> tuple[str, int]:
        """The (host, port) the server listens on."""
        if self._server is None:
            raise DriverError("phone bridge: not started")
        host, port = self._server.getsockname()[:2]
        return str(host), int(port)

    @property
    def connected(self) -> bool:
        """True while an authenticated phone holds the session."""
        return self._session is not None

    def start(self) -> None:
        """Bind, listen and serve in a thread.

        Raises:
            DriverError: If the address cannot be bound, or the bridge was started before.
        """
        if self._server is not None or self._stop.is_set():
            raise DriverError("phone bridge: already started (a bridge serves once)")
        try:
            server = socket.create_server((self._config.host, self._config.port))
        except OSError as error:
            raise DriverError(
                f"phone bridge: cannot listen on {self._config.host}:{self._config.port}: {error}"
            ) from error
        server.setblocking(False)
        self._selector.register(server, selectors.EVENT_READ)
        self._server = server
        self._thread = threading.Thread(target=self._serve, name="phone-bridge", daemon=True)
        self._thread.start()
        log.info("phone bridge: listening on %s:%d", *self.address)

    def latest_gps(self) -> GpsFix | None:
        """The session's latest fix, with `fresh=False` once older than `stale_after_s`; None without one."""
        fix = self._gps
        if fix is None or self._clock.now() - fix.time_s <= self._config.stale_after_s:
            return fix
        return GpsFix(fix.lat_deg, fix.lon_deg, fix.accuracy_m, fix.time_s, fresh=False)

    def latest_heading(self) -> CompassReading | None:
        """The session's latest magnetic compass heading in [0, 360); None without a session."""
        return self._heading

    def latest_camera(self) -> CameraFrame | None:
        """The session's latest camera frame; None without a session."""
        return self._camera

    def close(self) -> None:
        """Stop serving; every connection and the listening socket are closed (idempotent)."""
        if self._stop.is_set():
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        for peer in list(self._peers):
            self._end(peer, logging.INFO, "bridge closing")
        if self._server is not None:
            self._server.close()
        self._selector.close()

    # --- the server thread ---------------------------------------------------------------------

    def _serve(self) -> None:
        while not self._stop.is_set():
            for key, _ in self._selector.select(_POLL_S):
                if key.data is None:
                    self._accept()
                elif key.data in self._peers:  # not ended earlier in this batch
                    self._receive(key.data)
            self._expire()

    def _accept(self) -> None:
        assert self._server is not None
        for _ in range(_ACCEPTS_PER_POLL):
            try:
                sock, address = self._server.accept()
            except BlockingIOError:
                return
            except OSError as error:
                log.error("phone bridge: accept failed: %s", error)
                return
            sock.setblocking(False)
            name = f"{address[0]}:{address[1]}"
            now = self._clock.now()
            peer = _Peer(sock, name, BridgeParser(self._config.max_payload_bytes, name), now, now)
            self._peers.append(peer)
            self._selector.register(sock, selectors.EVENT_READ, peer)
            log.debug("phone bridge: connection from %s", name)
            pending = [p for p in self._peers if not p.session]
            if len(pending) > self._config.max_pending:
                self._drop(pending[0], f"more than {self._config.max_pending} unauthenticated connections")

    def _receive(self, peer: _Peer) -> None:
        limit = _READ_BYTES if peer.session else HELLO_LIMIT_BYTES - peer.received
        try:
            data = peer.sock.recv(limit)
        except BlockingIOError:
            return
        except OSError as error:
            self._drop(peer, f"connection failed: {error}")
            return
        if not data:
            self._end(peer, logging.WARNING if peer.session else logging.DEBUG, "closed by the phone")
            return
        peer.received += len(data)
        peer.last_s = self._clock.now()
        try:
            for message in peer.parser.feed(data):
                self._on_message(peer, message)
        except DriverError as error:
            self._drop(peer, str(error))
            return
        if not peer.session and peer.received >= HELLO_LIMIT_BYTES:
            self._drop(peer, f"no valid HELLO in the first {HELLO_LIMIT_BYTES} bytes")

    def _on_message(self, peer: _Peer, message: BridgeMessage) -> None:
        if isinstance(message, BridgeHello):
            if peer.session:
                raise DriverError("a second HELLO in one session")
            if not hmac.compare_digest(message.token.encode("utf-8"), self._token):
                raise DriverError("bad token")
            self._open_session(peer)
            return
        if not peer.session:
            raise DriverError(f"{type(message).__name__} before HELLO")
        peer.messages += 1
        problem = field_problem(message)
        if problem is not None:
            self._reject(peer, problem)
            return
        now = self._clock.now()
        if isinstance(message, BridgeGps):
            self._gps = GpsFix(message.lat_deg, message.lon_deg, message.accuracy_m, now)
        elif isinstance(message, BridgeHeading):
            self._heading = CompassReading(message.magnetic_deg % 360.0, "magnetic", now)
        else:
            rgb = np.frombuffer(message.rgb, dtype=np.uint8).reshape(message.height, message.width, 3)
            self._camera = CameraFrame(rgb, now)

    def _open_session(self, peer: _Peer) -> None:
        older = self._session
        peer.session = True
        self._session = peer  # first: the older session ends replaced, its readings kept for this one
        if older is not None:
            self._end(older, logging.WARNING, f"replaced by a newer session from {peer.name}")
        self.sessions += 1
        log.info("phone bridge: phone %s connected (session %d)", peer.name, self.sessions)

    def _reject(self, peer: _Peer, problem: str) -> None:
        """Log a rejected value once per run of the same problem; count every one."""
        if problem != peer.last_problem:
            log.warning("phone bridge: rejected a message from %s: %s", peer.name, problem)
            peer.last_problem = problem
        peer.rejected += 1
        self.rejected += 1

    def _expire(self) -> None:
        now = self._clock.now()
        for peer in list(self._peers):
            if not peer.session and now - peer.opened_s > self._config.hello_timeout_s:
                self._drop(peer, f"no valid HELLO within {self._config.hello_timeout_s:g} s "
                                 f"({peer.received} bytes received)")  # fmt: skip
            elif peer.session and now - peer.last_s > self._config.silence_timeout_s:
                self._end(
                    peer, logging.WARNING, f"went quiet: nothing for {self._config.silence_timeout_s:g} s"
                )

    def _drop(self, peer: _Peer, reason: str) -> None:
        """End a connection for bad input: logged as an error, then counted."""
        self._end(peer, logging.ERROR, reason, verb="dropped")
        self.errors += 1  # after the log, so a reader that sees the count also finds the entry

    def _end(self, peer: _Peer, level: int, reason: str, verb: str = "disconnected") -> None:
        """Log, then forget (a session with its readings) and close: whoever sees it gone finds the line."""
        what = "phone" if peer.session else "connection"
        stats = f" after {self._clock.now() - peer.opened_s:.1f} s, {peer.messages} messages, " \
                f"{peer.rejected} rejected" if peer.session else ""  # fmt: skip
        log.log(level, "phone bridge: %s %s %s: %s%s", what, peer.name, verb, reason, stats)
        if peer is self._session:
            self._session = None
            self._gps = self._heading = self._camera = None  # the robot goes neutral in its next tick
        self._peers.remove(peer)
        self._selector.unregister(peer.sock)
        peer.sock.close()

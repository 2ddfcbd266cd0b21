"""A fake ArduPilot Rover on a loopback TCP port, for tests of MAVLink clients and for `mavlink-sim`.

`FakeArduPilotRover` serves `tcp:127.0.0.1:PORT` as ArduPilot SITL serves `tcp:5760`, to several
clients at once (bt_nav, and a Mission Planner, QGroundControl or MAVProxy watching); what the vehicle
does is `fake_ardupilot_model.RoverAutopilot`, which is written from the MAVLink specification and
ArduPilot's documented behaviour, never from bt_nav's driver. Each client's bytes are parsed with
pymavlink's ardupilotmega dialect (a corrupt frame is dropped, as ArduPilot drops it).

For tests: every message received is logged (`received`: type, time, fields, sender); `go_silent`
stops all sending and makes it act on no input for a while (its radio's transmitter out: what reaches
it is logged, as the override bt_nav sends on the way out); `inject` writes
raw bytes (garbage, bad CRCs, cut frames); `send` sends any message as the vehicle (hostile field
values); `drop_connections` hangs up on every client. One thread runs it all; the controls may be
called from any other.
"""

from __future__ import annotations

import contextlib
import math
import selectors
import socket
import threading
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from bt_nav.clock import Clock, WallClock
from bt_nav.testing.fake_ardupilot_model import COMPONENT_ID, SYSTEM_ID, RoverAutopilot

LOOP_S = 0.002
"""The thread's longest wait for input: the pace of its steps and sends."""
MAX_CLIENTS = 8
JOIN_S = 5.0


@dataclass(frozen=True, slots=True)
class Received:
    """One message the fake received: its type, when (the fake's clock), its fields and its sender."""

    time_s: float
    type: str
    fields: dict[str, Any]
    system: int
    component: int


@dataclass(frozen=True, slots=True)
class _Client:
    sock: socket.socket
    parser: Any


class FakeArduPilotRover:
    """An ArduPilot Rover played over MAVLink on 127.0.0.1 (`with` starts and stops it).

    Args:
        rover: The autopilot's behaviour and body (default: a `RoverAutopilot` on a kinematic body).
        port: TCP port to listen on (0: a free one; see `url` once started).
        clock: Time of everything (default `WallClock`).
    """

    def __init__(
        self, rover: RoverAutopilot | None = None, port: int = 0, clock: Clock | None = None
    ) -> None:
        self.rover = rover if rover is not None else RoverAutopilot()
        self._port = port
        self._clock: Clock = clock if clock is not None else WallClock()
        self._lock = threading.RLock()
        self._mav = mavlink.MAVLink(None, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)
        self._selector = selectors.DefaultSelector()
        self._server: socket.socket | None = None
        self._clients: list[_Client] = []
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._outbox: list[bytes] = []
        self._drop_requested = False
        self._received: list[Received] = []
        self._silent_until = -math.inf

    @property
    def url(self) -> str:
        """The connection string of a MAVLink client (`tcp:127.0.0.1:PORT`)."""
        return f"tcp:127.0.0.1:{self._port}"

    @property
    def clients(self) -> int:
        """How many clients are connected."""
        with self._lock:
            return len(self._clients)

    def start(self) -> str:
        """Listen and start playing the vehicle; returns `url`."""
        server = socket.create_server(("127.0.0.1", self._port))
        server.setblocking(False)
        self._port = server.getsockname()[1]
        self._server = server
        self._selector.register(server, selectors.EVENT_READ)
        self._thread = threading.Thread(target=self._run, name=f"fake-ardupilot {self._port}", daemon=True)
        self._thread.start()
        return self.url

    def stop(self) -> None:
        """Stop playing and close every connection (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(JOIN_S)
        with self._lock:
            for client in self._clients:
                client.sock.close()
            self._clients.clear()
            if self._server is not None:
                self._server.close()
                self._server = None
        self._selector.close()

    def __enter__(self) -> FakeArduPilotRover:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # --- test controls ----------------------------------------------------------------------------

    def received(self, kind: str | None = None) -> list[Received]:
        """Every message received so far (of one type, if given), oldest first."""
        with self._lock:
            return [entry for entry in self._received if kind is None or entry.type == kind]

    def go_silent(self, seconds: float) -> None:
        """Send nothing and act on no input for `seconds` (what reaches it is still logged)."""
        with self._lock:
            self._silent_until = self._clock.now() + seconds

    def inject(self, data: bytes) -> None:
        """Write raw bytes to every client at the next step (also while silent)."""
        with self._lock:
            self._outbox.append(bytes(data))

    def frame(self, message: Any) -> bytes:
        """A message framed as this vehicle frames it (to corrupt before `inject`)."""
        with self._lock:
            data = bytes(message.pack(self._mav))
            self._mav.seq = (self._mav.seq + 1) % 256
            return data

    def send(self, message: Any) -> None:
        """Send any pymavlink message as the vehicle."""
        self.inject(self.frame(message))

    def drop_connections(self) -> None:
        """Hang up on every client at the next step; new connections are accepted."""
        with self._lock:
            self._drop_requested = True

    # --- the thread -------------------------------------------------------------------------------

    def _run(self) -> None:
        while not self._stop.is_set():
            for key, _ in self._selector.select(LOOP_S):
                if key.fileobj is self._server:
                    self._accept()
                elif isinstance(key.fileobj, socket.socket):
                    self._read(key.fileobj)
            with self._lock:
                self._step(self._clock.now())

    def _accept(self) -> None:
        assert self._server is not None
        with contextlib.suppress(BlockingIOError), self._lock:
            sock, _ = self._server.accept()
            if len(self._clients) >= MAX_CLIENTS:
                sock.close()
                return
            sock.setblocking(True)
            sock.settimeout(1.0)  # a client that stops reading is dropped, not waited for
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            parser = mavlink.MAVLink(None)
            parser.robust_parsing = True
            self._clients.append(_Client(sock, parser))
            self._selector.register(sock, selectors.EVENT_READ)

    def _read(self, sock: socket.socket) -> None:
        with self._lock:
            client = next((c for c in self._clients if c.sock is sock), None)
            if client is None:
                return
            try:
                data = sock.recv(4096)
            except OSError:
                data = b""
            if not data:
                self._disconnect(client)
                return
            now = self._clock.now()
            for message in client.parser.parse_buffer(data) or []:
                if message.get_msgId() < 0:  # BAD_DATA, or a message this dialect does not know
                    continue
                fields = {name: getattr(message, name) for name in message.get_fieldnames()}
                sender = (message.get_srcSystem(), message.get_srcComponent())
                self._received.append(Received(now, message.get_type(), fields, *sender))
                if now >= self._silent_until:  # a silent vehicle still logs what reached it, acts on none
                    for reply in self.rover.receive(message, now):
                        self._emit(reply)

    def _step(self, now: float) -> None:
        if self._drop_requested:
            self._drop_requested = False
            for client in list(self._clients):
                self._disconnect(client)
        outbox, self._outbox = self._outbox, []
        for data in outbox:
            self._write(data)
        for message in self.rover.tick(now, talking=now >= self._silent_until):
            self._emit(message)

    def _emit(self, message: Any) -> None:
        self._write(bytes(message.pack(self._mav)))
        self._mav.seq = (self._mav.seq + 1) % 256

    def _write(self, data: bytes) -> None:
        for client in list(self._clients):
            try:
                client.sock.sendall(data)
            except OSError:
                self._disconnect(client)

    def _disconnect(self, client: _Client) -> None:
        self._clients.remove(client)
        self._selector.unregister(client.sock)
        client.sock.close()

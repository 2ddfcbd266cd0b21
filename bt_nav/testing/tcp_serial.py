"""A serial device served over TCP, as ser2net serves one: for `socket://HOST:PORT` board URLs in tests.

Each TCP connection opens the device (so a fake board sees the host connect), relays bytes both ways,
and closes the device when the connection ends (the board sees the host go). One connection at a time.
"""

from __future__ import annotations

import contextlib
import os
import selectors
import socket
import threading
import tty

_CHUNK = 4096
_POLL_S = 0.05


class TcpSerialServer:
    """Serves the serial device at `device` on 127.0.0.1 (`port` 0 picks a free one)."""

    def __init__(self, device: str, port: int = 0) -> None:
        self._device = device
        self._server = socket.create_server(("127.0.0.1", port))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="tcp-serial", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        """The pyserial URL a host opens to reach the device."""
        return f"socket://127.0.0.1:{self._server.getsockname()[1]}"

    def close(self) -> None:
        """Stop serving and drop any connection (idempotent)."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._server.close()

    def _serve(self) -> None:
        self._server.settimeout(_POLL_S)
        while not self._stop.is_set():
            try:
                connection, _ = self._server.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            with connection:
                self._relay(connection)

    def _relay(self, connection: socket.socket) -> None:
        fd = os.open(self._device, os.O_RDWR | os.O_NOCTTY)
        try:
            if os.isatty(fd):
                tty.setraw(fd)  # bytes pass as they are, as pyserial opens a port
            with selectors.DefaultSelector() as selector:
                selector.register(connection, selectors.EVENT_READ, "tcp")
                selector.register(fd, selectors.EVENT_READ, "device")
                while not self._stop.is_set():
                    for key, _ in selector.select(_POLL_S):
                        if not self._pump(key.data, connection, fd):
                            return
        finally:
            os.close(fd)

    @staticmethod
    def _pump(side: str, connection: socket.socket, fd: int) -> bool:
        """Move one chunk from `side` to the other; False once either end has gone."""
        try:
            if side == "tcp":
                data = connection.recv(_CHUNK)
                if data:
                    os.write(fd, data)
            else:
                data = os.read(fd, _CHUNK)
                if data:
                    connection.sendall(data)
        except OSError:
            with contextlib.suppress(OSError):
                connection.shutdown(socket.SHUT_RDWR)
            return False
        return bool(data)

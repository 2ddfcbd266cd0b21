"""The byte pipe to a MAVLink vehicle: a TCP client, a UDP socket or a serial port, picked by address.

The addresses are pymavlink's connection strings (`mavlink_config.parse_url`), but the pipe is bt_nav's
own, because pymavlink's `mavutil` connections print to stdout on a hang-up, swallow write errors,
connect without a timeout, run or replay a file whose path they are given, and switch a process-wide
dialect on the first MAVLink 2 byte; bt_nav frames and parses the bytes itself (`mavlink_state`).

Every failure is an `OSError`: a hang-up (EOF) is a `ConnectionResetError`; a serial port's
`SerialException` is one already.
"""

from __future__ import annotations

import contextlib
import select
import socket
from typing import Any

import serial

from bt_nav.drivers.mavlink_config import Address
from bt_nav.errors import DriverError

READ_BYTES = 4096
"""The most bytes one read takes (a serial link at 921600 baud brings under 500 in 5 ms)."""
WRITE_TIMEOUT_S = 1.0
"""A write that cannot leave within this long fails (a stalled TCP peer, a jammed serial port)."""
SERIAL_READ_S = 0.05
"""A serial read returns after this long with whatever arrived."""


class MavlinkLink:
    """An open link: `read` what arrived (waiting up to a timeout), `write` a frame, `close`.

    Args:
        url: The address as written, for messages.
        address: The parsed address.
        baud: Serial baud rate.
        connect_timeout_s: How long a TCP connect may take.

    Raises:
        DriverError: Naming the address, if it cannot be opened.
    """

    def __init__(self, url: str, address: Address, baud: int, connect_timeout_s: float) -> None:
        self.url = url
        self._kind = address.kind
        self._socket: socket.socket | None = None
        self._serial: Any = None
        self._peer: tuple[str, int] | None = None  # udpin: whoever sent last
        try:
            if address.kind == "serial":
                self._serial = serial.serial_for_url(
                    address.host, baudrate=baud, timeout=SERIAL_READ_S, write_timeout=WRITE_TIMEOUT_S
                )
            elif address.kind == "tcp":
                self._socket = socket.create_connection(
                    (address.host, address.port), timeout=connect_timeout_s
                )
                self._socket.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            else:
                self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                if address.kind == "udpin":
                    self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                    self._socket.bind((address.host, address.port))
                else:
                    self._socket.connect((address.host, address.port))
            if self._socket is not None:
                self._socket.settimeout(WRITE_TIMEOUT_S)
        except (OSError, ValueError) as error:  # SerialException is an OSError; a bad serial URL a ValueError
            self.close()
            raise DriverError(f"{url}: cannot open the MAVLink link: {error}") from error

    def read(self, timeout_s: float) -> bytes:
        """The bytes that arrived, waiting up to `timeout_s` for some (b"" if none came)."""
        if self._serial is not None:
            return bytes(self._serial.read(max(1, self._serial.in_waiting)))
        sock = self._open_socket()
        readable, _, _ = select.select([sock], [], [], timeout_s)
        if not readable:
            return b""
        if self._kind == "tcp":
            data = sock.recv(READ_BYTES)
            if not data:
                raise ConnectionResetError(f"{self.url}: the vehicle closed the connection")
            return data
        try:
            data, sender = sock.recvfrom(65535)
        except ConnectionRefusedError:  # udpout: nobody listens there (yet); the heartbeat timeout says so
            return b""
        if self._kind == "udpin":
            self._peer = sender
        return data

    def write(self, data: bytes) -> None:
        """Send `data` whole (udpin: to whoever sent last; dropped before anyone did)."""
        if self._serial is not None:
            self._serial.write(data)
            return
        sock = self._open_socket()
        if self._kind == "tcp":
            sock.sendall(data)
        elif self._kind == "udpin":
            if self._peer is not None:
                sock.sendto(data, self._peer)
        else:
            with contextlib.suppress(ConnectionRefusedError):  # as in read: no listener there yet
                sock.send(data)

    def close(self) -> None:
        """Release the socket or port (idempotent)."""
        sock, self._socket = self._socket, None
        port, self._serial = self._serial, None
        if sock is not None:
            sock.close()
        if port is not None:
            port.close()

    def _open_socket(self) -> socket.socket:
        if self._socket is None:
            raise ConnectionResetError(f"{self.url}: closed")
        return self._socket

"""A GNSS receiver (or gpsd) on a loopback TCP port, for tests of NMEA readers and robot rigs.

The sentences are written from the NMEA 0183 formats, not from bt_nav's parser, so a test of the
parser against them checks it against the standard: `$` + talker + sentence + comma-separated fields
+ `*` + the XOR of every byte between `$` and `*` as two upper-case hex digits + CRLF. Positions are
`ddmm.mmmmm,N` / `dddmm.mmmmm,E`, times `hhmmss.ss`, dates `ddmmyy`.

`FakeNmeaStream` listens on 127.0.0.1 (`url` is `socket://127.0.0.1:PORT`, which pyserial opens) and
pushes every sentence to each connected client; it can drop its connections (the reader sees the
stream fail, then reconnects) and stop. As gpsd (`gpsd=True`) it greets each client with VERSION,
answers `?WATCH` with DEVICES and WATCH, and from then on pushes NMEA lines and JSON reports (ATT).
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import math
import selectors
import socket
import threading
from collections.abc import Iterable
from dataclasses import dataclass, field

from bt_nav.testing.polling import wait_for

__all__ = [
    "FakeNmeaStream",
    "gga",
    "gpsd_att",
    "hdt",
    "nmea_sentence",
    "rmc",
    "ths",
]

GPSD_DEVICE = "/dev/ttyFAKE0"
"""The device path the fake gpsd reports its receiver on."""
RMC_MODE = {0: "N", 1: "A", 2: "D", 3: "A", 4: "R", 5: "F", 6: "E"}
"""The RMC mode indicator (NMEA 2.3) of each GGA fix quality."""
_MINUTE_UNITS = 100_000
"""Minutes are written with five decimals: 1e-5 minute is under 2 cm."""
_POLL_S = 0.05


def nmea_sentence(body: str) -> bytes:
    """Frame a sentence body (`GNGGA,...`, without `$` and checksum) as `$body*hh` and CRLF."""
    checksum = 0
    for byte in body.encode("ascii"):
        checksum ^= byte
    return f"${body}*{checksum:02X}\r\n".encode("ascii")


def _angle(value_deg: float, degree_digits: int, hemispheres: str) -> str:
    """`ddmm.mmmmm,N` (latitude, 2 degree digits) or `dddmm.mmmmm,E` (longitude, 3 digits)."""
    units = round(abs(value_deg) * 60 * _MINUTE_UNITS)  # integer arithmetic: never 60.00000 minutes
    degrees, rest = divmod(units, 60 * _MINUTE_UNITS)
    minutes, fraction = divmod(rest, _MINUTE_UNITS)
    hemisphere = hemispheres[0] if value_deg >= 0 else hemispheres[1]
    return f"{degrees:0{degree_digits}d}{minutes:02d}.{fraction:05d},{hemisphere}"


def _utc(time: dt.time) -> str:
    return f"{time.hour:02d}{time.minute:02d}{time.second:02d}.{time.microsecond // 10_000:02d}"


def gga(
    lat_deg: float,
    lon_deg: float,
    utc: dt.time,
    quality: int = 1,
    hdop: float = 1.0,
    satellites: int = 10,
    talker: str = "GN",
) -> bytes:
    """A GGA (fix data) sentence: time, position, quality, satellites in use, HDOP, altitude.

    Args:
        lat_deg: Latitude in degrees (south negative).
        lon_deg: Longitude in degrees (west negative).
        utc: The fix's UTC time of day.
        quality: GGA fix quality (0 no fix, 1 autonomous, 2 differential, 4 RTK fixed, 5 RTK float, 6 DR).
        hdop: Horizontal dilution of precision.
        satellites: Satellites in use.
        talker: The two-letter talker id (GN: any GNSS, GP: GPS).
    """
    fields = [
        _utc(utc),
        _angle(lat_deg, 2, "NS"),
        _angle(lon_deg, 3, "EW"),
        str(quality),
        f"{satellites:02d}",
        f"{hdop:.2f}",
        "20.0,M,-33.0,M,,",  # altitude and geoid separation in metres; no differential age or station
    ]
    return nmea_sentence(f"{talker}GGA," + ",".join(fields))


def rmc(
    lat_deg: float,
    lon_deg: float,
    utc: dt.datetime,
    quality: int = 1,
    talker: str = "GN",
) -> bytes:
    """An RMC (recommended minimum) sentence in the NMEA 2.3 form, whose last field is the mode.

    Args:
        lat_deg: Latitude in degrees (south negative).
        lon_deg: Longitude in degrees (west negative).
        utc: The fix's UTC date and time.
        quality: GGA fix quality, written as status (A valid, V void for 0) and mode indicator.
        talker: The two-letter talker id.
    """
    fields = [
        _utc(utc.time()),
        "A" if quality > 0 else "V",
        _angle(lat_deg, 2, "NS"),
        _angle(lon_deg, 3, "EW"),
        "0.00",  # speed over ground, knots
        "",  # course over ground: none while still
        f"{utc.day:02d}{utc.month:02d}{utc.year % 100:02d}",
        "",  # magnetic variation
        "",  # its direction
        RMC_MODE.get(quality, "A"),
    ]
    return nmea_sentence(f"{talker}RMC," + ",".join(fields))


def _degrees(heading_deg: float | None) -> str:
    if heading_deg is None:
        return ""
    return f"{heading_deg:.2f}" if math.isfinite(heading_deg) else str(heading_deg)


def hdt(heading_deg: float | None, talker: str = "GN") -> bytes:
    """An HDT (heading, true) sentence; None leaves the heading field empty (no heading)."""
    return nmea_sentence(f"{talker}HDT,{_degrees(heading_deg)},T")


def ths(heading_deg: float | None, status: str = "A", talker: str = "GN") -> bytes:
    """A THS (true heading and status) sentence; status A autonomous, E estimated, M manual, S sim, V void."""
    return nmea_sentence(f"{talker}THS,{_degrees(heading_deg)},{status}")


def gpsd_att(heading_deg: float | None, mag_st: str | None = None, time: str | None = None) -> bytes:
    """A gpsd ATT report as one JSON line: `heading` in degrees from true north, `mag_st` its status."""
    report: dict[str, object] = {"class": "ATT", "device": GPSD_DEVICE, "mode": 3}
    if time is not None:
        report["time"] = time
    if heading_deg is not None:
        report["heading"] = heading_deg
    if mag_st is not None:
        report["mag_st"] = mag_st
    return _json_line(report)


def _json_line(report: dict[str, object]) -> bytes:
    return json.dumps(report, separators=(",", ":")).encode("ascii") + b"\r\n"


_GPSD_VERSION = _json_line(
    {"class": "VERSION", "release": "3.25", "rev": "3.25", "proto_major": 3, "proto_minor": 15}
)
_GPSD_DEVICES = _json_line(
    {
        "class": "DEVICES",
        "devices": [{"class": "DEVICE", "path": GPSD_DEVICE, "driver": "NMEA0183", "activated": "now"}],
    }
)
_GPSD_WATCH = _json_line(
    {"class": "WATCH", "enable": True, "json": True, "nmea": True, "raw": 0, "scaled": False}
)


@dataclass(eq=False)
class _Client:
    sock: socket.socket
    ready: bool
    received: bytearray = field(default_factory=bytearray)


class FakeNmeaStream:
    """A receiver's NMEA stream, or gpsd, served to every client of a loopback TCP port.

    Args:
        port: TCP port on 127.0.0.1 (0 picks a free one; reuse a stopped fake's to play a restart).
        gpsd: Play gpsd: greet, answer `?WATCH`, and push only to clients that sent it.
        talker: Talker id of the sentences (GN: multi-GNSS).
        start_utc: UTC of the first epoch; each `send_fix` is one second later than the previous.

    Attributes:
        commands: Every line a client sent (gpsd's `?WATCH=...`), in arrival order.
        connections: Connections accepted so far.
    """

    def __init__(
        self,
        port: int = 0,
        gpsd: bool = False,
        talker: str = "GN",
        start_utc: dt.datetime | None = None,
    ) -> None:
        self._gpsd = gpsd
        self._talker = talker
        self._epoch = start_utc if start_utc is not None else dt.datetime(2026, 6, 1, 12, 0, 0)
        self._server = socket.create_server(("127.0.0.1", port))
        self._server.setblocking(False)
        self._port = int(self._server.getsockname()[1])
        self._selector = selectors.DefaultSelector()
        self._selector.register(self._server, selectors.EVENT_READ)
        self._clients: list[_Client] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="fake-nmea", daemon=True)
        self._started = False
        self.commands: list[bytes] = []
        self.connections = 0

    @property
    def port(self) -> int:
        """The TCP port it listens on (or did, once stopped)."""
        return self._port

    @property
    def url(self) -> str:
        """The pyserial URL of the stream: `socket://127.0.0.1:PORT`."""
        return f"socket://127.0.0.1:{self.port}"

    @property
    def clients(self) -> int:
        """Connected clients that are sent data (as gpsd: those that sent `?WATCH`)."""
        with self._lock:
            return sum(client.ready for client in self._clients)

    def start(self) -> FakeNmeaStream:
        """Start accepting clients; returns itself."""
        self._started = True
        self._thread.start()
        return self

    def wait_for_clients(self, count: int = 1, timeout_s: float = 2.0) -> bool:
        """Wait (wall time) until `count` clients are sent data; True if they are."""
        return wait_for(lambda: self.clients >= count, timeout_s)

    def send_fix(
        self,
        lat_deg: float,
        lon_deg: float,
        hdop: float = 1.0,
        quality: int = 1,
        sentences: Iterable[str] = ("GGA", "RMC"),
    ) -> None:
        """Push one epoch's fix, one second after the previous epoch, as GGA and/or RMC.

        Args:
            lat_deg: Latitude in degrees.
            lon_deg: Longitude in degrees.
            hdop: Horizontal dilution of precision (GGA).
            quality: GGA fix quality (0: no fix; RMC then says V/N).
            sentences: Which sentences carry it, in order.
        """
        self._epoch += dt.timedelta(seconds=1)
        out = b""
        for sentence in sentences:
            if sentence == "GGA":
                out += gga(lat_deg, lon_deg, self._epoch.time(), quality, hdop, talker=self._talker)
            elif sentence == "RMC":
                out += rmc(lat_deg, lon_deg, self._epoch, quality, talker=self._talker)
            else:
                raise ValueError(f"Expected `sentences` of GGA and RMC, actually: {sentence!r}")
        self.send_raw(out)

    def send_heading(self, heading_deg: float | None, sentence: str = "HDT", status: str = "A") -> None:
        """Push a true heading as HDT or THS (with its status); None sends an empty heading field."""
        if sentence == "HDT":
            self.send_raw(hdt(heading_deg, self._talker))
        elif sentence == "THS":
            self.send_raw(ths(heading_deg, status, self._talker))
        else:
            raise ValueError(f"Expected `sentence` HDT or THS, actually: {sentence!r}")

    def send_att(self, heading_deg: float | None, mag_st: str | None = None) -> None:
        """Push a gpsd ATT report (gpsd only) with this true heading and magnetometer status."""
        if not self._gpsd:
            raise ValueError("ATT reports come from gpsd: make the stream with gpsd=True")
        self.send_raw(gpsd_att(heading_deg, mag_st))

    def send_raw(self, data: bytes) -> None:
        """Push bytes as they are (corrupted sentences, partial lines) to every client sent data."""
        with self._lock:
            clients = [client for client in self._clients if client.ready]
        for client in clients:
            try:
                client.sock.sendall(data)
            except OSError:  # the client hung up (or was dropped meanwhile)
                with self._lock:
                    self._remove(client)

    def drop_connections(self) -> None:
        """Close every client connection at once (the stream fails); new clients are still accepted."""
        with self._lock:
            for client in list(self._clients):
                self._remove(client)

    def stop(self) -> None:
        """Close every connection and the listening port (idempotent)."""
        if self._stop.is_set():
            return
        self._stop.set()
        if self._started:
            self._thread.join(timeout=2.0)
        self.drop_connections()
        self._selector.close()
        self._server.close()

    def __enter__(self) -> FakeNmeaStream:
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    # --- the server thread -----------------------------------------------------------------------

    def _serve(self) -> None:
        while not self._stop.is_set():
            events = self._selector.select(_POLL_S)
            with self._lock:
                for key, _ in events:
                    if key.data is None:
                        self._accept()
                    elif key.data in self._clients:  # not dropped since the select
                        self._receive(key.data)

    def _accept(self) -> None:
        """Take a new client (lock held)."""
        try:
            sock, _ = self._server.accept()
        except BlockingIOError:
            return
        sock.settimeout(2.0)  # a client that stops reading fails its send, not the test
        client = _Client(sock, ready=not self._gpsd)
        self._clients.append(client)
        self._selector.register(sock, selectors.EVENT_READ, client)
        self.connections += 1
        if self._gpsd:
            self._send_reply(client, _GPSD_VERSION)

    def _receive(self, client: _Client) -> None:
        """Read what a client sent and answer gpsd's commands (lock held)."""
        try:
            data = client.sock.recv(4096)  # ready: the selector said so, and the client is still ours
        except OSError:
            data = b""
        if not data:
            self._remove(client)
            return
        client.received += data
        while b"\n" in client.received:
            line, _, rest = bytes(client.received).partition(b"\n")
            client.received[:] = rest
            self.commands.append(line.strip())
            if self._gpsd and line.startswith(b"?WATCH"):
                self._send_reply(client, _GPSD_DEVICES + _GPSD_WATCH)
                client.ready = True

    def _send_reply(self, client: _Client, data: bytes) -> None:
        """Answer one client (lock held); one that cannot take it is hung up on."""
        try:
            client.sock.sendall(data)
        except OSError:
            self._remove(client)

    def _remove(self, client: _Client) -> None:
        """Forget a client and close its connection (lock held; a forgotten one is left alone)."""
        if client not in self._clients:
            return
        self._clients.remove(client)
        self._selector.unregister(client.sock)
        with contextlib.suppress(OSError):  # the peer may be gone already
            client.sock.shutdown(socket.SHUT_RDWR)
        client.sock.close()

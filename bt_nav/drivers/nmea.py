"""GPS fixes from NMEA 0183 (GGA and RMC), from a serial receiver or gpsd, parsed with pynmeagps.

`NmeaFixParser` is the I/O-free core: fed bytes, it frames lines, skips blank lines, vendor (`$P...`)
and other sentences, rejects corrupted lines (bad or missing checksum, two sentences spliced
together, non-ASCII, over-long) with a logged reason, and turns GGA/RMC into `GpsFix` records.
No-fix sentences (GGA quality 0, RMC status V or mode N, empty or 0,0 positions) yield nothing: a
missing fix is never reported as a position. One fix is produced per receiver epoch (GGA and RMC of
the same UTC time are one fix). `NmeaGpsReader` runs the parser on a port picked by URL in a thread
and marks a held fix stale (`fresh=False`) once it is older than `stale_after_s`.

Accuracy: `accuracy_m = HDOP * UERE`, the 1-sigma horizontal error of a receiver whose per-satellite
range error (user equivalent range error, 1 sigma) is UERE. UERE by GGA fix quality: 5.0 m for an
autonomous (SPS) or PPS fix, 2.0 m with differential/SBAS corrections, 0.3 m for float RTK, 0.02 m
for fixed RTK, 10 m for dead reckoning; these are typical published figures, not per-receiver
calibrations. RMC carries no HDOP, so an RMC-only fix uses the last HDOP seen in a GGA, or 2.0.
"""

from __future__ import annotations

import datetime as dt
import logging
import threading

import serial
from pynmeagps import NMEAReader
from pynmeagps.exceptions import NMEAMessageError, NMEAParseError, NMEATypeError

from bt_nav.blackboard.sensors import CameraFrame, GpsFix, Heading
from bt_nav.clock import Clock, WallClock
from bt_nav.errors import DriverError

log = logging.getLogger(__name__)

UERE_M: dict[int, float] = {1: 5.0, 2: 2.0, 3: 5.0, 4: 0.02, 5: 0.3, 6: 10.0}
"""1-sigma user equivalent range error in metres, by GGA fix quality (0 = no fix)."""
DEFAULT_HDOP = 2.0
"""HDOP assumed for an RMC fix before any GGA gave one."""
MAX_LINE_BYTES = 160
"""Longer lines are rejected (NMEA allows 82 characters; some receivers exceed it a little)."""
RMC_MODE_QUALITY = {"A": 1, "D": 2, "E": 6, "F": 5, "R": 4, "P": 1}
"""GGA-equivalent quality of each RMC mode indicator ('N' means no fix)."""
GPSD_WATCH_NMEA = b'?WATCH={"enable":true,"nmea":true}\n'
"""What a gpsd client sends to get raw NMEA on gpsd's TCP port (2947)."""

_PARSE_ERRORS = (NMEAParseError, NMEAMessageError, NMEATypeError, ValueError, TypeError)


class NmeaFixParser:
    """Incremental NMEA-to-`GpsFix` parser without I/O.

    Args:
        clock: Stamps each fix with the time its sentence arrived (default `WallClock`).
        source: Name of the stream, for log messages.

    Attributes:
        rejected: Lines rejected as corrupted so far.
        no_fix: GGA/RMC sentences that reported no fix.
    """

    def __init__(self, clock: Clock | None = None, source: str = "nmea") -> None:
        self._clock: Clock = clock if clock is not None else WallClock()
        self._source = source
        self._buffer = bytearray()
        self._hdop: float | None = None
        self._last_epoch: dt.time | None = None
        self._line_number = 0
        self.rejected = 0
        self.no_fix = 0

    @property
    def buffered(self) -> int:
        """Bytes of an unfinished line held (at most `MAX_LINE_BYTES`)."""
        return len(self._buffer)

    def feed(self, data: bytes) -> list[GpsFix]:
        """Take bytes from the receiver; return the fixes of the lines they complete.

        Args:
            data: Raw bytes, in arrival order (CRLF or LF line ends).
        """
        fixes: list[GpsFix] = []
        for chunk in data.splitlines(keepends=True):
            self._buffer += chunk
            if not chunk.endswith((b"\n", b"\r")):
                self._limit_partial()
                continue
            line = bytes(self._buffer).strip()
            self._buffer.clear()
            fix = self._line(line)
            if fix is not None:
                fixes.append(fix)
        return fixes

    def _limit_partial(self) -> None:
        if len(self._buffer) > MAX_LINE_BYTES:
            self._reject(bytes(self._buffer[:40]), f"no line end within {MAX_LINE_BYTES} bytes")
            self._buffer.clear()

    def _reject(self, line: bytes, reason: str) -> None:
        self.rejected += 1
        log.warning("%s: line %d rejected (%s): %r", self._source, self._line_number, reason, line)

    def _line(self, line: bytes) -> GpsFix | None:
        if not line:
            return None
        self._line_number += 1
        problem = _framing_problem(line)
        if problem is not None:
            self._reject(line, problem)
            return None
        if line[3:7] not in (b"GGA,", b"RMC,") or line.startswith(b"$P"):
            return None  # another sentence or a vendor one: not ours
        try:
            message = NMEAReader.parse(line, validate=1)  # 1: verify the checksum
        except _PARSE_ERRORS as error:
            self._reject(line, str(error))
            return None
        if message is None:
            return None
        return self._fix(message)

    def _fix(self, message: object) -> GpsFix | None:
        kind = getattr(message, "msgID", "")
        quality = _gga_quality(message) if kind == "GGA" else _rmc_quality(message)
        if kind == "GGA":
            self._remember_hdop(message, quality)
        position = _position(message)
        if quality is None or position is None:
            self.no_fix += 1
            return None
        epoch = getattr(message, "time", None)
        if isinstance(epoch, dt.time) and epoch == self._last_epoch:
            return None  # the other sentence of an epoch already reported
        self._last_epoch = epoch if isinstance(epoch, dt.time) else None
        hdop = _number(getattr(message, "HDOP", None)) if kind == "GGA" else None
        accuracy = UERE_M[quality] * (hdop or self._hdop or DEFAULT_HDOP)
        return GpsFix(position[0], position[1], accuracy, self._clock.now(), fresh=True)

    def _remember_hdop(self, message: object, quality: int | None) -> None:
        hdop = _number(getattr(message, "HDOP", None))
        if hdop is not None and hdop > 0 and quality != 0:
            self._hdop = hdop


def _framing_problem(line: bytes) -> str | None:
    if not line.isascii():
        return "non-ASCII bytes"
    if not line.startswith(b"$"):
        return "does not start with '$'"
    if line.count(b"$") > 1:
        return "two sentences spliced together"
    star = line.rfind(b"*")
    if star < 0 or len(line) - star != 3:
        return "no checksum"
    return None


def _number(value: object) -> float | None:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    return None


def _gga_quality(message: object) -> int | None:
    quality = getattr(message, "quality", None)
    if isinstance(quality, int) and quality in UERE_M:
        return quality
    if quality == "" and _position(message) is not None:
        return 1  # an empty quality field with a position: an autonomous fix (u-blox 5)
    return None


def _rmc_quality(message: object) -> int | None:
    if getattr(message, "status", "") != "A":
        return None
    mode = getattr(message, "posMode", "") or "A"  # NMEA < 2.3 has no mode field
    return RMC_MODE_QUALITY.get(str(mode))


def _position(message: object) -> tuple[float, float] | None:
    lat = _number(getattr(message, "lat", None))
    lon = _number(getattr(message, "lon", None))
    if lat is None or lon is None or (lat == 0.0 and lon == 0.0):
        return None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        return None
    return lat, lon


class NmeaGpsReader:
    """Reads NMEA from a port in a thread and keeps the latest fix.

    The URL is anything pyserial opens: `/dev/ttyUSB0`, `socket://host:2947` for gpsd (with
    `gpsd_watch=True`) or a raw NMEA TCP feed, `loop://` in tests.

    Args:
        url: pyserial URL of the receiver.
        clock: Time source for stamps and staleness (default `WallClock`).
        baudrate: Serial speed (4800 is the NMEA default; ignored by sockets).
        gpsd_watch: Send gpsd's WATCH command asking for raw NMEA after connecting.
        stale_after_s: A fix older than this is returned with `fresh=False`.
    """

    def __init__(
        self,
        url: str,
        clock: Clock | None = None,
        baudrate: int = 4800,
        gpsd_watch: bool = False,
        stale_after_s: float = 2.0,
    ) -> None:
        self._url = url
        self._clock: Clock = clock if clock is not None else WallClock()
        self._baudrate = baudrate
        self._gpsd_watch = gpsd_watch
        self._stale_after_s = stale_after_s
        self._parser = NmeaFixParser(self._clock, source=url)
        self._latest: GpsFix | None = None
        self._port: serial.SerialBase | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Open the port and start reading.

        Raises:
            DriverError: If the port cannot be opened.
        """
        try:
            self._port = serial.serial_for_url(self._url, baudrate=self._baudrate, timeout=0.1)
            if self._gpsd_watch:
                self._port.write(GPSD_WATCH_NMEA)
        except (serial.SerialException, OSError, ValueError) as error:
            raise DriverError(f"{self._url}: cannot open the GPS stream: {error}") from error
        self._thread = threading.Thread(target=self._run, name=f"nmea {self._url}", daemon=True)
        self._thread.start()

    def latest_gps(self) -> GpsFix | None:
        """The latest fix, with `fresh=False` once it is older than `stale_after_s`."""
        fix = self._latest
        if fix is None or self._clock.now() - fix.time_s <= self._stale_after_s:
            return fix
        return GpsFix(fix.lat_deg, fix.lon_deg, fix.accuracy_m, fix.time_s, fresh=False)

    def latest_heading(self) -> Heading | None:
        """NMEA receivers give no compass heading here: always None."""
        return None

    def latest_camera(self) -> CameraFrame | None:
        """NMEA receivers give no camera: always None."""
        return None

    def close(self) -> None:
        """Stop reading and close the port."""
        self._stop.set()
        port, self._port = self._port, None
        if port is not None and hasattr(port, "cancel_read"):
            port.cancel_read()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if port is not None:
            port.close()

    def _run(self) -> None:
        port = self._port
        while port is not None and not self._stop.is_set():
            try:
                data = port.read(port.in_waiting or 1)
            except (serial.SerialException, OSError) as error:
                log.error("%s: GPS stream lost: %s", self._url, error)
                return
            for fix in self._parser.feed(data):
                self._latest = fix

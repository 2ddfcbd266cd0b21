"""GPS fixes (GGA, RMC) and true headings (HDT, THS, gpsd's ATT) from a serial receiver or gpsd.

`NmeaFixParser` is the I/O-free core: fed bytes, it frames lines, skips blank lines, vendor (`$P...`)
and other sentences, rejects corrupted lines (bad or missing checksum, two sentences spliced
together, non-ASCII, over-long) with a logged reason, and turns GGA/RMC into `GpsFix` records and
HDT/THS (a dual-antenna receiver's true heading) into `CompassReading`s of north "true", parsed with
pynmeagps. No-fix sentences (GGA quality 0, RMC status V or mode N, empty or 0,0 positions) yield
nothing: a missing fix is never reported as a position. One fix is produced per receiver epoch (GGA
and RMC of the same UTC time are one fix). A heading field that is empty, or a THS whose status is
not A (autonomous) or E (estimated), yields no heading: V is "not valid", and M (manual input) and S
(simulator) are not measurements of this vehicle. A heading outside [0, 360] degrees is rejected.

gpsd: told `gpsd_json`, the parser also takes gpsd's JSON reports (lines starting with '{', at most
`MAX_JSON_BYTES`) between the NMEA lines and reads the true heading of each ATT report; fixes still
come from the NMEA lines, so both paths share one set of rules. Malformed JSON is a logged rejection.

`NmeaGpsReader` runs the parser on a port picked by URL in a thread, marks a held fix stale
(`fresh=False`) once it is older than `stale_after_s` and holds a heading that long at most. When the
stream fails it drops both at once (the robot goes neutral rather than drive on a held reading) and
reopens the port with a backoff until it is back or `close()`d.

Accuracy: `accuracy_m = HDOP * UERE`, the 1-sigma horizontal error of a receiver whose per-satellite
range error (user equivalent range error, 1 sigma) is UERE. UERE by GGA fix quality: 5.0 m for an
autonomous (SPS) or PPS fix, 2.0 m with differential/SBAS corrections, 0.3 m for float RTK, 0.02 m
for fixed RTK, 10 m for dead reckoning; these are typical published figures, not per-receiver
calibrations. RMC carries no HDOP, so an RMC-only fix uses the last HDOP seen in a GGA, or 2.0.
"""

from __future__ import annotations

import datetime as dt
import json
import logging
import math
import threading

import serial
from pynmeagps import NMEAReader
from pynmeagps.exceptions import NMEAMessageError, NMEAParseError, NMEATypeError

from bt_nav.blackboard.sensors import CameraFrame, GpsFix
from bt_nav.clock import Clock, WallClock
from bt_nav.drivers.sources import RECONNECT_FIRST_S, RECONNECT_MAX_S, CompassReading
from bt_nav.errors import DriverError

log = logging.getLogger(__name__)

UERE_M: dict[int, float] = {1: 5.0, 2: 2.0, 3: 5.0, 4: 0.02, 5: 0.3, 6: 10.0}
"""1-sigma user equivalent range error in metres, by GGA fix quality (0 = no fix)."""
DEFAULT_HDOP = 2.0
"""HDOP assumed for an RMC fix before any GGA gave one."""
MAX_LINE_BYTES = 160
"""Longer lines are rejected (NMEA allows 82 characters; some receivers exceed it a little)."""
MAX_JSON_BYTES = 10240
"""Longer gpsd JSON lines are rejected (gpsd's own bound on a report, GPS_JSON_RESPONSE_MAX)."""
RMC_MODE_QUALITY = {"A": 1, "D": 2, "E": 6, "F": 5, "R": 4, "P": 1}
"""GGA-equivalent quality of each RMC mode indicator ('N' means no fix)."""
THS_HEADING_MODES = frozenset({"A", "E"})
"""THS status indicators whose heading is a measurement: autonomous and estimated (dead reckoning)."""
ATT_ALARMS = frozenset({"C", "L", "P", "V"})
"""ATT `mag_st` codes that void the heading: the calibration, low, high and voltage alarms of the
device codes gpsd documents (TNT compasses'); other devices' codes and warnings keep it."""
GPSD_WATCH = b'?WATCH={"enable":true,"json":true,"nmea":true}\n'
"""What a gpsd client sends to get raw NMEA and JSON reports (ATT headings) on gpsd's port (2947)."""

NmeaReading = GpsFix | CompassReading
"""What a line gives: a position fix, or a true heading."""

_PARSE_ERRORS = (NMEAParseError, NMEAMessageError, NMEATypeError, ValueError, TypeError)
_PORT_ERRORS = (serial.SerialException, OSError, ValueError)
_SENTENCES = (b"GGA,", b"RMC,", b"HDT,", b"THS,")
_LOGGED_JSON_BYTES = 80


class NmeaFixParser:
    """Incremental NMEA (and gpsd JSON) parser without I/O: bytes in, fixes and headings out.

    Args:
        clock: Stamps each fix and heading with the time its line arrived (default `WallClock`).
        source: Name of the stream, for log messages.
        gpsd_json: Also take gpsd's JSON reports (lines starting with '{') and their ATT headings.

    Attributes:
        rejected: Lines rejected as corrupted so far.
        no_fix: GGA/RMC sentences that reported no fix.
        no_heading: HDT/THS sentences and ATT reports that gave no heading (empty, not valid, alarm).
    """

    def __init__(self, clock: Clock | None = None, source: str = "nmea", gpsd_json: bool = False) -> None:
        self._clock: Clock = clock if clock is not None else WallClock()
        self._source = source
        self._gpsd_json = gpsd_json
        self._buffer = bytearray()
        self._hdop: float | None = None
        self._last_epoch: dt.time | None = None
        self._line_number = 0
        self.rejected = 0
        self.no_fix = 0
        self.no_heading = 0

    @property
    def buffered(self) -> int:
        """Bytes of an unfinished line held (at most `MAX_LINE_BYTES`, or `MAX_JSON_BYTES` for JSON)."""
        return len(self._buffer)

    def feed(self, data: bytes) -> list[NmeaReading]:
        """Take bytes from the receiver; return the fixes and headings of the lines they complete.

        Args:
            data: Raw bytes, in arrival order (CRLF or LF line ends).

        Returns:
            The readings in the order of their lines: `GpsFix` for a fix, `CompassReading` for a heading.
        """
        readings: list[NmeaReading] = []
        for chunk in data.splitlines(keepends=True):
            self._buffer += chunk
            if not chunk.endswith((b"\n", b"\r")):
                self._limit_partial()
                continue
            line = bytes(self._buffer).strip()
            self._buffer.clear()
            reading = self._line(line)
            if reading is not None:
                readings.append(reading)
        return readings

    def reset(self) -> None:
        """Forget the unfinished line and what the receiver said: a reopened stream starts afresh."""
        self._buffer.clear()
        self._hdop = None
        self._last_epoch = None

    def _limit_partial(self) -> None:
        limit = MAX_JSON_BYTES if self._is_json(self._buffer) else MAX_LINE_BYTES
        if len(self._buffer) > limit:
            self._reject(bytes(self._buffer[:40]), f"no line end within {limit} bytes")
            self._buffer.clear()

    def _is_json(self, line: bytes | bytearray) -> bool:
        return self._gpsd_json and line.startswith(b"{")

    def _reject(self, line: bytes, reason: str) -> None:
        self.rejected += 1
        log.warning("%s: line %d rejected (%s): %r", self._source, self._line_number, reason, line)

    def _line(self, line: bytes) -> NmeaReading | None:
        if not line:
            return None
        self._line_number += 1
        if self._is_json(line):
            return self._json(line)
        problem = _framing_problem(line)
        if problem is not None:
            self._reject(line, problem)
            return None
        if line[3:7] not in _SENTENCES or line.startswith(b"$P"):
            return None  # another sentence or a vendor one: not ours
        try:
            message = NMEAReader.parse(line, validate=1)  # 1: verify the checksum
        except _PARSE_ERRORS as error:
            self._reject(line, str(error))
            return None
        if message is None:
            return None
        if getattr(message, "msgID", "") in ("HDT", "THS"):
            return self._nmea_heading(message, line)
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

    def _nmea_heading(self, message: object, line: bytes) -> CompassReading | None:
        if getattr(message, "msgID", "") == "HDT":
            return self._true_heading(getattr(message, "headingT", ""), line)
        if getattr(message, "mi", "") not in THS_HEADING_MODES:
            self.no_heading += 1  # not valid, manual input or simulated: not this vehicle's heading
            return None
        return self._true_heading(getattr(message, "headt", ""), line)

    def _json(self, line: bytes) -> CompassReading | None:
        shown = line[:_LOGGED_JSON_BYTES]
        if len(line) > MAX_JSON_BYTES:
            self._reject(shown, f"JSON longer than {MAX_JSON_BYTES} bytes")
            return None
        try:
            report = json.loads(line)
        except (ValueError, RecursionError) as error:  # decode errors of JSON and UTF-8 are ValueErrors
            self._reject(shown, f"malformed JSON: {error}")
            return None
        if not isinstance(report, dict):
            self._reject(shown, "JSON that is not an object")
            return None
        if report.get("class") != "ATT":
            return None  # VERSION, DEVICES, WATCH, TPV, SKY...: fixes come from the NMEA lines
        status = report.get("mag_st")
        if isinstance(status, str) and status in ATT_ALARMS:
            self.no_heading += 1
            return None
        return self._true_heading(report.get("heading"), shown)

    def _true_heading(self, value: object, line: bytes) -> CompassReading | None:
        if value is None or value == "":
            self.no_heading += 1  # the receiver has no heading now (one antenna lost, not yet solved)
            return None
        heading = _number(value)
        if heading is None or not (math.isfinite(heading) and 0.0 <= heading <= 360.0):
            self._reject(line, f"heading {value!r:.40} is not in [0, 360] degrees")
            return None
        return CompassReading(heading % 360.0, "true", self._clock.now())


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
    """Reads NMEA from a port in a thread and keeps the latest fix and true heading.

    The URL is anything pyserial opens: `/dev/ttyUSB0`, `socket://host:2947` for gpsd (with
    `gpsd_watch=True`) or a raw NMEA TCP feed, `loop://` in tests. A failed read drops the fix and
    heading at once; the port is then reopened after 0.5 s, the wait doubling to 5 s between failed
    attempts, with one log line when the stream is lost and one when it is back.

    Args:
        url: pyserial URL of the receiver.
        clock: Time source for stamps and staleness (default `WallClock`).
        baudrate: Serial speed (4800 is the NMEA default; ignored by sockets).
        gpsd_watch: Send gpsd's WATCH command (raw NMEA and JSON) after each connect and read its
            ATT headings.
        stale_after_s: A fix older than this is returned with `fresh=False`, a heading not at all.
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
        self._wall = WallClock()
        self._baudrate = baudrate
        self._gpsd_watch = gpsd_watch
        self._stale_after_s = stale_after_s
        self._parser = NmeaFixParser(self._clock, source=url, gpsd_json=gpsd_watch)
        self._latest: GpsFix | None = None
        self._heading: CompassReading | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Open the port and start reading.

        Raises:
            DriverError: If the port cannot be opened.
        """
        port = self._open()
        self._thread = threading.Thread(target=self._run, args=(port,), name=f"nmea {self._url}", daemon=True)
        self._thread.start()

    def latest_gps(self) -> GpsFix | None:
        """The latest fix, with `fresh=False` once it is older than `stale_after_s`; None while lost."""
        fix = self._latest
        if fix is None or self._clock.now() - fix.time_s <= self._stale_after_s:
            return fix
        return GpsFix(fix.lat_deg, fix.lon_deg, fix.accuracy_m, fix.time_s, fresh=False)

    def latest_heading(self) -> CompassReading | None:
        """The latest true heading, stamped with its arrival; None once older than `stale_after_s`."""
        heading = self._heading
        if heading is None or self._clock.now() - heading.time_s > self._stale_after_s:
            return None
        return heading

    def latest_camera(self) -> CameraFrame | None:
        """NMEA receivers give no camera: always None."""
        return None

    def close(self) -> None:
        """Stop reading; the reader thread, which owns the port, closes it (waits for it up to 1 s)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=1.0)

    def _open(self) -> serial.SerialBase:
        """Open the port (and ask gpsd for its reports), or raise `DriverError` naming it."""
        try:
            port = serial.serial_for_url(self._url, baudrate=self._baudrate, timeout=0.1)
        except _PORT_ERRORS as error:
            raise DriverError(f"{self._url}: cannot open the GPS stream: {error}") from error
        if self._gpsd_watch:
            try:
                port.write(GPSD_WATCH)
            except _PORT_ERRORS as error:
                _close(port)
                raise DriverError(f"{self._url}: cannot ask gpsd for reports: {error}") from error
        return port

    def _run(self, port: serial.SerialBase) -> None:
        """The reader thread: read until `close()`, reopening the port whenever the stream fails."""
        current: serial.SerialBase | None = port
        while current is not None:
            error = self._read(current)
            if error is not None:  # dropped before the close, which may linger (pyserial's sockets: 0.3 s)
                self._latest = self._heading = None
                self._parser.reset()
                log.error("%s: GPS stream lost (%s): fix and heading dropped; reopening", self._url, error)
            _close(current)
            if error is None:
                return
            current = self._reopen()

    def _read(self, port: serial.SerialBase) -> Exception | None:
        """Feed the parser until `close()` (None) or the port fails (the error)."""
        while not self._stop.is_set():
            try:
                data = port.read(port.in_waiting or 1)
            except _PORT_ERRORS as error:
                return None if self._stop.is_set() else error
            for reading in self._parser.feed(data):
                if isinstance(reading, GpsFix):
                    self._latest = reading
                else:
                    self._heading = reading
        return None

    def _reopen(self) -> serial.SerialBase | None:
        """Retry opening the port with a doubling backoff; None once `close()` is called."""
        lost_s = self._wall.now()
        delay_s = RECONNECT_FIRST_S
        while not self._stop.wait(delay_s):
            try:
                port = self._open()
            except DriverError as error:
                log.debug("%s: still lost: %s", self._url, error)
                delay_s = min(2 * delay_s, RECONNECT_MAX_S)
                continue
            if self._stop.is_set():
                _close(port)
                return None
            log.info("%s: GPS stream back after %.1f s", self._url, self._wall.now() - lost_s)
            return port
        return None


def _close(port: serial.SerialBase) -> None:
    """Close a port whose link may already be dead; a failure to close changes nothing."""
    try:
        port.close()
    except _PORT_ERRORS as error:
        log.debug("%s: close failed: %s", port.name, error)

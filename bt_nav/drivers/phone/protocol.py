"""bt_nav's phone bridge protocol: framing and field checks, with no I/O (docs/phone_protocol.md).

Every message is a 12-byte big-endian header (magic `BTNV`, version, type, reserved, payload length)
then the payload. `BridgeParser` turns a byte stream into messages with a hard memory bound and
fails for good on a framing error (the stream cannot be trusted after one); `field_problem` says why
a well-framed GPS or HEADING message carries values a robot must not act on.
"""

from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass
from typing import Annotated

from pydantic import AfterValidator

from bt_nav.errors import DriverError

BRIDGE_MAGIC = b"BTNV"
BRIDGE_VERSION = 1
BRIDGE_HEADER = struct.Struct(">4sBBHI")
MIN_TOKEN_BYTES = 8
MAX_TOKEN_BYTES = 64
HELLO_LIMIT_BYTES = BRIDGE_HEADER.size + MAX_TOKEN_BYTES
"""The most bytes a connection may send before its HELLO is complete (one maximal HELLO)."""


def checked_token(token: str) -> str:
    """The bridge's shared secret, if its UTF-8 length is within bounds (a `ValueError` says why not)."""
    size = len(token.encode("utf-8"))
    if not MIN_TOKEN_BYTES <= size <= MAX_TOKEN_BYTES:
        raise ValueError(f"Expected a token of {MIN_TOKEN_BYTES}..{MAX_TOKEN_BYTES} bytes, actually: {size}")
    return token


BridgeToken = Annotated[str, AfterValidator(checked_token)]
"""A bridge token field of a pydantic model (the bridge's settings, a hardware file's `bridge:` entry)."""
MAX_ACCURACY_M = 1000.0
"""A fix whose accuracy estimate is worse than this is rejected."""
MAX_HEADING_DEG = 360.0
"""Headings are accepted in [-360, 360] degrees and normalised to [0, 360)."""
MAX_FRAME_SIDE = 4096
DEFAULT_MAX_PAYLOAD_BYTES = 1 << 20
_GPS = struct.Struct(">ddf")
_HEADING = struct.Struct(">f")
_CAMERA = struct.Struct(">HH")


class BridgeType(enum.IntEnum):
    """Message types of the bridge protocol."""

    HELLO = 1
    GPS = 2
    HEADING = 3
    CAMERA = 4


@dataclass(frozen=True, slots=True)
class BridgeHello:
    """The first message of a connection.

    Args:
        token: The shared secret.
    """

    token: str


@dataclass(frozen=True, slots=True)
class BridgeGps:
    """A position fix from the phone.

    Args:
        lat_deg: Latitude in degrees.
        lon_deg: Longitude in degrees.
        accuracy_m: The phone's accuracy estimate in metres.
    """

    lat_deg: float
    lon_deg: float
    accuracy_m: float


@dataclass(frozen=True, slots=True)
class BridgeHeading:
    """A compass reading from the phone.

    Args:
        magnetic_deg: Heading from magnetic north, clockwise, in degrees.
    """

    magnetic_deg: float


@dataclass(frozen=True, slots=True)
class BridgeCamera:
    """A camera frame from the phone.

    Args:
        width: Pixels per row.
        height: Rows.
        rgb: width x height x 3 bytes, row-major RGB.
    """

    width: int
    height: int
    rgb: bytes


BridgeMessage = BridgeHello | BridgeGps | BridgeHeading | BridgeCamera


def encode_bridge(message: BridgeMessage) -> bytes:
    """Frame one bridge message (header + payload)."""
    kind, payload = _payload(message)
    return BRIDGE_HEADER.pack(BRIDGE_MAGIC, BRIDGE_VERSION, kind, 0, len(payload)) + payload


def _payload(message: BridgeMessage) -> tuple[BridgeType, bytes]:
    if isinstance(message, BridgeHello):
        return BridgeType.HELLO, message.token.encode("utf-8")
    if isinstance(message, BridgeGps):
        return BridgeType.GPS, _GPS.pack(message.lat_deg, message.lon_deg, message.accuracy_m)
    if isinstance(message, BridgeHeading):
        return BridgeType.HEADING, _HEADING.pack(message.magnetic_deg)
    return BridgeType.CAMERA, _CAMERA.pack(message.width, message.height) + message.rgb


class BridgeParser:
    """Incremental, I/O-free parser of the bridge protocol with a hard memory bound.

    It never holds more than one header plus `max_payload_bytes`. After a malformed message the
    stream cannot be trusted: `feed` raises `DriverError` then and on every later call.

    Args:
        max_payload_bytes: The largest payload accepted.
        peer: Name of the peer, for error messages.
    """

    def __init__(self, max_payload_bytes: int = DEFAULT_MAX_PAYLOAD_BYTES, peer: str = "phone"):
        self._max = max_payload_bytes
        self._peer = peer
        self._buffer = bytearray()
        self._header: tuple[int, int] | None = None  # (type, length) once read
        self._failure: str | None = None

    @property
    def buffered(self) -> int:
        """Bytes held for an unfinished message."""
        return len(self._buffer)

    @property
    def limit(self) -> int:
        """The most bytes this parser ever holds."""
        return BRIDGE_HEADER.size + self._max

    def feed(self, data: bytes) -> list[BridgeMessage]:
        """Take bytes from the peer; return the messages they complete.

        Raises:
            DriverError: On bad magic, version, type, size or payload (now or earlier).
        """
        if self._failure is not None:
            raise DriverError(self._failure)
        messages: list[BridgeMessage] = []
        view = memoryview(data)
        while True:
            target = BRIDGE_HEADER.size if self._header is None else self._header[1]
            need = target - len(self._buffer)
            if need > 0:
                if not view:
                    return messages
                taken = view[:need]
                self._buffer += taken
                view = view[len(taken) :]
                if len(self._buffer) < target:
                    return messages
            self._advance(messages)

    def _advance(self, messages: list[BridgeMessage]) -> None:
        if self._header is None:
            self._header = self._read_header(bytes(self._buffer))
            self._buffer.clear()
            return
        kind, _ = self._header
        payload = bytes(self._buffer)
        self._buffer.clear()
        self._header = None
        messages.append(self._decode(kind, payload))

    def _fail(self, reason: str) -> DriverError:
        self._failure = f"{self._peer}: malformed bridge message: {reason}"
        self._buffer.clear()
        return DriverError(self._failure)

    def _read_header(self, header: bytes) -> tuple[int, int]:
        magic, version, kind, reserved, length = BRIDGE_HEADER.unpack(header)
        if magic != BRIDGE_MAGIC:
            raise self._fail(f"expected magic {BRIDGE_MAGIC!r}, actually: {magic!r}")
        if version != BRIDGE_VERSION:
            raise self._fail(f"expected version {BRIDGE_VERSION}, actually: {version}")
        if kind not in BridgeType.__members__.values() or reserved != 0:
            raise self._fail(f"unknown message type {kind} (reserved field {reserved})")
        if length > self._max:
            raise self._fail(f"payload of {length} bytes exceeds the limit of {self._max}")
        return kind, length

    def _decode(self, kind: int, payload: bytes) -> BridgeMessage:
        try:
            return _DECODERS[BridgeType(kind)](payload)
        except (ValueError, struct.error, UnicodeDecodeError) as error:
            raise self._fail(f"bad {BridgeType(kind).name} payload: {error}") from error


def _decode_hello(payload: bytes) -> BridgeMessage:
    if not 1 <= len(payload) <= MAX_TOKEN_BYTES:
        raise ValueError(f"token of {len(payload)} bytes (1..{MAX_TOKEN_BYTES} allowed)")
    return BridgeHello(payload.decode("utf-8"))


def _decode_gps(payload: bytes) -> BridgeMessage:
    return BridgeGps(*_GPS.unpack(payload))


def _decode_heading(payload: bytes) -> BridgeMessage:
    (heading,) = _HEADING.unpack(payload)
    return BridgeHeading(heading)


def _decode_camera(payload: bytes) -> BridgeMessage:
    width, height = _CAMERA.unpack(payload[: _CAMERA.size])
    pixels = payload[_CAMERA.size :]
    if not (0 < width <= MAX_FRAME_SIDE and 0 < height <= MAX_FRAME_SIDE):
        raise ValueError(f"frame size {width} x {height}")
    if len(pixels) != width * height * 3:
        raise ValueError(f"{len(pixels)} pixel bytes for {width} x {height} x 3")
    return BridgeCamera(width, height, pixels)


_DECODERS = {
    BridgeType.HELLO: _decode_hello,
    BridgeType.GPS: _decode_gps,
    BridgeType.HEADING: _decode_heading,
    BridgeType.CAMERA: _decode_camera,
}


def field_problem(message: BridgeMessage) -> str | None:
    """Why a decoded GPS or HEADING message must not reach the robot, or None when it may.

    Rejected: non-finite values, latitude outside [-90, 90] or longitude outside [-180, 180] degrees,
    the (0, 0) fix phones report before they have one, accuracy outside [0, 1000] m, and headings
    outside [-360, 360] degrees.
    """
    if isinstance(message, BridgeGps):
        lat, lon, accuracy = message.lat_deg, message.lon_deg, message.accuracy_m
        if not all(math.isfinite(value) for value in (lat, lon, accuracy)):
            return f"GPS with a non-finite value: lat {lat}, lon {lon}, accuracy {accuracy:.7g}"
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return f"GPS position out of range: lat {lat}, lon {lon} (expected [-90, 90], [-180, 180])"
        if lat == 0.0 and lon == 0.0:
            return "GPS fix at (0, 0): the phone has no fix yet"
        if not 0.0 <= accuracy <= MAX_ACCURACY_M:
            return f"GPS accuracy {accuracy:.7g} m out of range (expected 0..{MAX_ACCURACY_M:g} m)"
    elif isinstance(message, BridgeHeading):
        heading = message.magnetic_deg
        if not math.isfinite(heading):
            return f"heading {heading} is not finite"
        if not -MAX_HEADING_DEG <= heading <= MAX_HEADING_DEG:
            return f"heading {heading:.7g} deg out of range (expected -360..360)"
    return None

"""The phone: camera, GPS and compass of the robot, over two TCP protocols.

(a) The lab's phone app (`KarlXing/ABR_NAVIGATOR`, `IOIOService.java` / `IOIO.java`) is a TCP
server on port 21111. The laptop connects and sends a 3-byte password, then four big-endian int32
settings: speed pulse (µs), starting step, tilt pulse (µs), move period (ms). The phone answers the
handshake with one camera frame. Then, per step, the laptop sends a big-endian int32 step number and
steering pulse (µs); when the step is the one the phone expects, it drives for the move period and
answers with one raw frame: width x height big-endian ARGB int32 pixels (160 x 120 here). Step -1
asks for a fresh frame without moving; any other step is ignored (no answer). `LabPhoneClient`
drives the app as is.

(b) bt_nav's own bridge protocol, for a phone app that streams GPS fixes, compass and camera to the
laptop (`PhoneBridge` is the server; it binds to 127.0.0.1 unless told otherwise). Every message is
a 12-byte big-endian header then a payload:

| field | type | value |
|---|---|---|
| magic | 4 bytes | `BTNV` |
| version | uint8 | 1 |
| type | uint8 | 1 HELLO, 2 GPS, 3 HEADING, 4 CAMERA |
| reserved | uint16 | 0 |
| length | uint32 | payload bytes, at most `max_payload_bytes` |

Payloads: HELLO the shared token (UTF-8, 1..64 bytes; must come first, compared in constant time);
GPS float64 latitude and longitude (degrees), float32 accuracy (m); HEADING float32 magnetic heading
(degrees); CAMERA uint16 width and height, then width x height x 3 RGB bytes. A malformed or oversize
message is logged as an error and ends the connection; a declared length is checked before any
payload byte is buffered, so memory stays bounded.
"""

from __future__ import annotations

import enum
import hmac
import logging
import math
import socket
import struct
import threading
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from bt_nav.blackboard.sensors import CameraFrame, GpsFix, Heading
from bt_nav.clock import Clock, WallClock
from bt_nav.errors import DriverError, DriverTimeout

log = logging.getLogger(__name__)

# --- (a) the lab's phone app -----------------------------------------------------------------

LAB_PHONE_PORT = 21111
"""The TCP port the lab's app listens on."""
LAB_FRAME_WIDTH = 160
LAB_FRAME_HEIGHT = 120
LAB_PASSWORD_BYTES = 3
LAB_FRESH_FRAME_STEP = -1
"""The step number that asks the app for a new frame without moving."""
_INT32 = struct.Struct(">i")
_LAB_SETTINGS = struct.Struct(">iiii")
_LAB_STEP = struct.Struct(">ii")


@dataclass(frozen=True, slots=True)
class LabSettings:
    """What the laptop tells the lab's app after the password.

    Args:
        speed_pulse_us: Throttle pulse while a step moves, in microseconds.
        starting_step: Number of the first step (the app's `steps_done`).
        tilt_pulse_us: Camera tilt pulse, in microseconds.
        move_period_ms: How long each step drives, in milliseconds.
    """

    speed_pulse_us: int = 1600
    starting_step: int = 0
    tilt_pulse_us: int = 1500
    move_period_ms: int = 1000


def encode_lab_handshake(password: str, settings: LabSettings) -> bytes:
    """The password and the four settings, as the lab's app reads them.

    Raises:
        DriverError: If the password is not exactly 3 ASCII characters.
    """
    raw = password.encode("ascii", errors="replace")
    if len(raw) != LAB_PASSWORD_BYTES or not password.isascii():
        raise DriverError(f"Expected a 3-character ASCII phone password, actually: {password!r}")
    return raw + _LAB_SETTINGS.pack(
        settings.speed_pulse_us,
        settings.starting_step,
        settings.tilt_pulse_us,
        settings.move_period_ms,
    )


def encode_lab_step(step: int, steering_us: int) -> bytes:
    """One step request: step number (or -1 for a fresh frame) and steering pulse (µs)."""
    return _LAB_STEP.pack(step, steering_us)


def decode_argb_frame(data: bytes, width: int, height: int, time_s: float) -> CameraFrame:
    """Turn big-endian ARGB int32 pixels (row-major) into an RGB `CameraFrame`.

    Raises:
        DriverError: If `data` is not width x height x 4 bytes.
    """
    if len(data) != width * height * 4:
        raise DriverError(f"Expected {width * height * 4} frame bytes, actually: {len(data)}")
    argb = np.frombuffer(data, dtype=np.uint8).reshape(height, width, 4)
    return CameraFrame(np.ascontiguousarray(argb[:, :, 1:4]), time_s)


def recv_exactly(sock: socket.socket, size: int, what: str) -> bytes:
    """Read exactly `size` bytes of `what` from `sock`.

    Raises:
        DriverTimeout: If the socket's timeout passes first.
        DriverError: If the connection fails or closes first.
    """
    chunks = bytearray()
    while len(chunks) < size:
        try:
            chunk = sock.recv(min(65536, size - len(chunks)))
        except TimeoutError:
            raise DriverTimeout(f"no {what} within the socket timeout") from None
        except OSError as error:
            raise DriverError(f"connection failed while reading {what}: {error}") from error
        if not chunk:
            raise DriverError(f"connection closed while reading {what}")
        chunks += chunk
    return bytes(chunks)


class LabPhoneClient:
    """The laptop side of the lab's road-following link: steering out, camera frames in.

    Args:
        host: The phone's address.
        password: The 3-character password typed into the app.
        settings: Speed, starting step, tilt and move period.
        port: The app's TCP port.
        width: Frame width in pixels (the app's preview size).
        height: Frame height in pixels.
        timeout_s: How long to wait for a frame (a step drives for the move period first).
        clock: Time stamps of frames (default `WallClock`).
    """

    def __init__(
        self,
        host: str,
        password: str,
        settings: LabSettings | None = None,
        port: int = LAB_PHONE_PORT,
        width: int = LAB_FRAME_WIDTH,
        height: int = LAB_FRAME_HEIGHT,
        timeout_s: float = 5.0,
        clock: Clock | None = None,
    ) -> None:
        self._address = (host, port)
        self._settings = settings if settings is not None else LabSettings()
        self._handshake = encode_lab_handshake(password, self._settings)
        self._size = (width, height)
        self._timeout_s = timeout_s
        self._clock: Clock = clock if clock is not None else WallClock()
        self._sock: socket.socket | None = None
        self._step = self._settings.starting_step

    @property
    def next_step(self) -> int:
        """The step number the phone expects next."""
        return self._step

    def connect(self) -> CameraFrame:
        """Connect, send password and settings, and return the phone's first frame.

        Raises:
            DriverError: If the phone cannot be reached or hangs up (wrong password).
            DriverTimeout: If no frame arrives within `timeout_s`.
        """
        try:
            self._sock = socket.create_connection(self._address, timeout=self._timeout_s)
            self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._sock.sendall(self._handshake)
        except OSError as error:
            raise DriverError(f"{self._name}: cannot connect to the phone: {error}") from error
        return self._read_frame("the first frame")

    def step(self, steering_us: int) -> CameraFrame:
        """Drive one step with `steering_us` and return the frame the phone takes after it."""
        frame = self._exchange(self._step, steering_us, f"the frame of step {self._step}")
        self._step += 1
        return frame

    def refresh(self, steering_us: int = 1500) -> CameraFrame:
        """Ask for a fresh frame without moving (step -1)."""
        return self._exchange(LAB_FRESH_FRAME_STEP, steering_us, "a fresh frame (step -1)")

    def close(self) -> None:
        """Close the connection (the app then restarts its server)."""
        sock, self._sock = self._sock, None
        if sock is not None:
            sock.close()

    @property
    def _name(self) -> str:
        return f"{self._address[0]}:{self._address[1]}"

    def _exchange(self, step: int, steering_us: int, what: str) -> CameraFrame:
        if self._sock is None:
            raise DriverError(f"{self._name}: not connected to the phone")
        try:
            self._sock.sendall(encode_lab_step(step, steering_us))
        except OSError as error:
            raise DriverError(f"{self._name}: sending step {step} failed: {error}") from error
        return self._read_frame(what)

    def _read_frame(self, what: str) -> CameraFrame:
        assert self._sock is not None
        width, height = self._size
        try:
            data = recv_exactly(self._sock, width * height * 4, what)
        except DriverTimeout as error:
            raise DriverTimeout(f"{self._name}: {error} ({self._timeout_s} s)") from None
        except DriverError as error:
            raise DriverError(f"{self._name}: {error}") from error
        return decode_argb_frame(data, width, height, self._clock.now())


# --- (b) the bt_nav bridge protocol ------------------------------------------------------------

BRIDGE_MAGIC = b"BTNV"
BRIDGE_VERSION = 1
BRIDGE_HEADER = struct.Struct(">4sBBHI")
MAX_TOKEN_BYTES = 64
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
    lat, lon, accuracy = _GPS.unpack(payload)
    if not (-90 <= lat <= 90 and -180 <= lon <= 180 and 0 <= accuracy < math.inf):
        raise ValueError(f"position {lat}, {lon} or accuracy {accuracy} out of range")
    return BridgeGps(lat, lon, accuracy)


def _decode_heading(payload: bytes) -> BridgeMessage:
    (heading,) = _HEADING.unpack(payload)
    if not math.isfinite(heading):
        raise ValueError(f"heading {heading}")
    return BridgeHeading(heading % 360.0)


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


class PhoneBridgeConfig(BaseModel):
    """Where the bridge listens and what it accepts."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    token: str = Field(min_length=8, max_length=MAX_TOKEN_BYTES, description="Shared secret.")
    host: str = Field("127.0.0.1", description="Bind address; loopback unless told otherwise.")
    port: int = Field(5760, ge=0, le=65535, description="TCP port (0 picks a free one).")
    max_payload_bytes: int = Field(DEFAULT_MAX_PAYLOAD_BYTES, gt=0, le=64 << 20)
    hello_timeout_s: float = Field(2.0, gt=0, description="Time allowed for the HELLO.")
    stale_after_s: float = Field(2.0, gt=0, description="A fix older than this is not fresh.")


class PhoneBridge:
    """TCP server for the bridge protocol that keeps the latest GPS fix, heading and frame.

    Headings are returned with `true_deg` equal to `magnetic_deg`: the robot driver applies the
    declination, which needs the position.

    Args:
        config: Address, token and limits.
        clock: Time stamps and staleness (default `WallClock`).

    Attributes:
        errors: Connections ended by a malformed message or a bad token.
    """

    def __init__(self, config: PhoneBridgeConfig, clock: Clock | None = None) -> None:
        self._config = config
        self._clock: Clock = clock if clock is not None else WallClock()
        self._server: socket.socket | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._gps: GpsFix | None = None
        self._heading: Heading | None = None
        self._camera: CameraFrame | None = None
        self.errors = 0

    @property
    def address(self) -> tuple[str, int]:
        """The (host, port) the server listens on."""
        if self._server is None:
            raise DriverError("phone bridge: not started")
        host, port = self._server.getsockname()[:2]
        return str(host), int(port)

    def start(self) -> None:
        """Bind, listen and serve in a thread.

        Raises:
            DriverError: If the address cannot be bound.
        """
        try:
            server = socket.create_server((self._config.host, self._config.port))
        except OSError as error:
            raise DriverError(
                f"phone bridge: cannot listen on {self._config.host}:{self._config.port}: {error}"
            ) from error
        server.settimeout(0.1)
        self._server = server
        self._thread = threading.Thread(target=self._serve, name="phone-bridge", daemon=True)
        self._thread.start()

    def latest_gps(self) -> GpsFix | None:
        """The latest fix, with `fresh=False` once older than `stale_after_s`."""
        fix = self._gps
        if fix is None or self._clock.now() - fix.time_s <= self._config.stale_after_s:
            return fix
        return GpsFix(fix.lat_deg, fix.lon_deg, fix.accuracy_m, fix.time_s, fresh=False)

    def latest_heading(self) -> Heading | None:
        """The latest compass heading (true_deg still magnetic)."""
        return self._heading

    def latest_camera(self) -> CameraFrame | None:
        """The latest camera frame."""
        return self._camera

    def close(self) -> None:
        """Stop serving and close the socket."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self._server is not None:
            self._server.close()

    def _serve(self) -> None:
        assert self._server is not None
        while not self._stop.is_set():
            try:
                conn, peer = self._server.accept()
            except TimeoutError:
                continue
            except OSError as error:
                log.error("phone bridge: accept failed: %s", error)
                return
            with conn:
                self._handle(conn, f"{peer[0]}:{peer[1]}")

    def _handle(self, conn: socket.socket, peer: str) -> None:
        parser = BridgeParser(self._config.max_payload_bytes, peer)
        conn.settimeout(self._config.hello_timeout_s)
        authenticated = False
        while not self._stop.is_set():
            try:
                data = conn.recv(65536)
                if not data:
                    return
                for message in parser.feed(data):
                    authenticated = self._accept(message, authenticated)
                if authenticated:
                    conn.settimeout(0.1)  # from now on only to notice `close()`
            except TimeoutError:
                if not authenticated:
                    self._reject(peer, "no HELLO in time")
                    return
            except (DriverError, OSError) as error:
                self._reject(peer, str(error))
                return

    def _reject(self, peer: str, reason: str) -> None:
        log.error("phone bridge: dropped %s: %s", peer, reason)
        self.errors += 1  # after the log, so a reader that sees the count also finds the entry

    def _accept(self, message: BridgeMessage, authenticated: bool) -> bool:
        if isinstance(message, BridgeHello):
            expected = self._config.token.encode("utf-8")
            if not hmac.compare_digest(message.token.encode("utf-8"), expected):
                raise DriverError("bad token")
            return True
        if not authenticated:
            raise DriverError(f"{type(message).__name__} before HELLO")
        now = self._clock.now()
        if isinstance(message, BridgeGps):
            self._gps = GpsFix(message.lat_deg, message.lon_deg, message.accuracy_m, now)
        elif isinstance(message, BridgeHeading):
            self._heading = Heading(message.magnetic_deg, message.magnetic_deg, now)
        else:
            rgb = np.frombuffer(message.rgb, dtype=np.uint8).reshape(message.height, message.width, 3)
            self._camera = CameraFrame(rgb, now)
        return True

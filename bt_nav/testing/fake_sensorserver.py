"""The Android app SensorServer (umer0586/SensorServer) as a loopback WebSocket server, for tests and rigs.

It speaks the app's public format: `/gps` streams `Location` objects as the app writes them (the
`getLastKnownLocation` text message answers with the last one, `lastKnowLocation: true`);
`/sensor/connect?type=T` streams `{"values", "timestamp", "accuracy"}` events of sensor T, and
`/sensors/connect?types=[...]` the same with a `type` field; `/touchscreen` is accepted (no touches
happen). Requests are refused as the app refuses them: the handshake is accepted, then closed at once
with the app's code and reason (4001 sensor not found, 4002 unsupported request, 4003 parameter
missing, 4009 location permission denied, ...); stopping closes every client with 4004.

The server runs its own asyncio loop in a thread; `push_*`, `send_raw` and `drop` may be called from
any other thread (a test, a simulator's rig) and return once the messages are sent.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
import urllib.parse
from collections.abc import Callable, Coroutine, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Literal, TypeVar

import numpy as np
from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.exceptions import ConnectionClosed

from bt_nav.clock import Clock, WallClock
from bt_nav.drivers.android_orientation import Mount, rotation_vector_for
from bt_nav.errors import DriverError

ROTATION_VECTOR = "android.sensor.rotation_vector"
"""The string type of Android's rotation vector sensor."""
EPOCH_MS = 1_704_067_200_000
"""Location `time` (UTC milliseconds) at clock time 0: 2024-01-01T00:00:00Z."""
MAX_CLIENTS = 16
"""Connections beyond this many are closed at once (1013, try again later)."""
CALL_TIMEOUT_S = 5.0
"""Longest a caller waits for the server's loop to do what it asked."""

Stream = Literal["gps", "sensor"]
"""Which clients `send_raw` writes to: location clients, or clients of any sensor."""

R = TypeVar("R")


@dataclass(frozen=True)
class _Subscription:
    """What one client asked for: locations, or events of these sensor types."""

    gps: bool = False
    sensor_types: tuple[str, ...] = ()
    tagged: bool = False  # multi-sensor clients get each event's `type`


_Wants = Callable[[_Subscription], bool]
"""Whether a client gets a message."""
_Render = Callable[[_Subscription], str]
"""A message's text for a client."""


class FakeSensorServer:
    """SensorServer on 127.0.0.1, serving pushed locations and sensor events to its clients.

    Args:
        port: TCP port (0: a free one, kept across `stop()` and `start()`, as an app restart would).
        sensors: String types of the sensors the phone has (others are refused with 4001).
        gps_permission: False plays an app without location permission (`/gps` closed with 4009).
        clock: Source of the messages' timestamps (default `WallClock`).
    """

    def __init__(
        self,
        port: int = 0,
        *,
        sensors: Sequence[str] = (ROTATION_VECTOR,),
        gps_permission: bool = True,
        clock: Clock | None = None,
    ) -> None:
        self._port = port
        self._sensors = frozenset(sensor.lower() for sensor in sensors)
        self._gps_permission = gps_permission
        self._clock: Clock = clock if clock is not None else WallClock()
        self._clients: dict[ServerConnection, _Subscription] = {}
        self._last_location: dict[str, object] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._server: Server | None = None

    @property
    def port(self) -> int:
        """The port it listens on (after `start()`)."""
        return self._port

    @property
    def url(self) -> str:
        """The app's base URL, as a client is configured with it."""
        return f"ws://127.0.0.1:{self._port}"

    def __enter__(self) -> FakeSensorServer:
        return self.start()

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.stop()

    def start(self) -> FakeSensorServer:
        """Start listening (again, on the same port, after a `stop()`); returns itself."""
        if self._thread is not None:
            return self
        loop = asyncio.new_event_loop()
        self._loop = loop
        self._thread = threading.Thread(target=loop.run_forever, name="fake-sensorserver", daemon=True)
        self._thread.start()
        try:
            self._server = self._call(self._open())
        except OSError as error:
            self.stop()
            raise DriverError(f"FakeSensorServer cannot listen on 127.0.0.1:{self._port}: {error}") from error
        return self

    def stop(self) -> None:
        """Close every client with 4004 "Server stopped", as the app does, and stop listening."""
        if self._loop is None or self._thread is None:
            return
        with contextlib.suppress(DriverError):
            self._call(self._shutdown())
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=CALL_TIMEOUT_S)
        if not self._thread.is_alive():
            self._loop.close()
        self._loop, self._thread, self._server = None, None, None

    def clients(self, stream: str = "gps") -> int:
        """Connected clients of `gps` or of a sensor's string type (one snapshot, from any thread)."""
        key = stream.lower()
        subscriptions = list(self._clients.values())
        return sum(1 for sub in subscriptions if (sub.gps if key == "gps" else key in sub.sensor_types))

    def push_location(
        self,
        lat_deg: float,
        lon_deg: float,
        accuracy_m: float = 3.0,
        *,
        altitude_m: float = 0.0,
        bearing_deg: float = 0.0,
        speed_mps: float = 0.0,
        time_ms: int | None = None,
    ) -> int:
        """Send a location to every `/gps` client, as the app's `Location.toJson`; returns how many."""
        now_s = self._clock.now()
        location: dict[str, object] = {
            "longitude": lon_deg,
            "latitude": lat_deg,
            "altitude": altitude_m,
            "bearing": _float32(bearing_deg),
            "accuracy": _float32(accuracy_m),
            "speed": _float32(speed_mps),
            "time": time_ms if time_ms is not None else EPOCH_MS + round(now_s * 1000.0),
            "lastKnowLocation": False,
            "speedAccuracyMetersPerSecond": 0.5,
            "bearingAccuracyDegrees": 10.0,
            "elapsedRealtimeNanos": _nanos(now_s),
            "verticalAccuracyMeters": _float32(2.0 * accuracy_m),
            "elapsedRealtimeAgeMillis": 0,
            "elapsedRealtimeUncertaintyNanos": 1_000_000.0,
        }
        self._last_location = location
        return self._broadcast(lambda sub: sub.gps, lambda _: json.dumps(location))

    def push_rotation_vector(self, values: Sequence[float], *, accuracy: int = 3) -> int:
        """Send a rotation vector event to every rotation vector client; returns how many."""
        event: dict[str, object] = {
            "values": [_float32(value) for value in values],
            "timestamp": _nanos(self._clock.now()),
            "accuracy": accuracy,
        }

        def text(sub: _Subscription) -> str:
            return json.dumps(event | {"type": ROTATION_VECTOR} if sub.tagged else event)

        return self._broadcast(lambda sub: ROTATION_VECTOR in sub.sensor_types, text)

    def push_heading(
        self,
        azimuth_deg: float,
        mount: Mount = "upright",
        *,
        pitch_deg: float = 0.0,
        roll_deg: float = 0.0,
        heading_accuracy_rad: float = 0.05,
    ) -> int:
        """Send the 5-value rotation vector a phone in `mount` reports at this magnetic heading."""
        values = rotation_vector_for(azimuth_deg, mount, pitch_deg, roll_deg)
        return self.push_rotation_vector([*values.tolist(), heading_accuracy_rad])

    def send_raw(self, stream: Stream, message: str | bytes) -> int:
        """Send any frame (malformed, hostile) to every client of `gps` or of any sensor."""
        return self._broadcast(lambda sub: sub.gps if stream == "gps" else bool(sub.sensor_types), message)

    def drop(self, code: int | None = 4004, reason: str = "Server stopped") -> None:
        """Close every connection with `code` and `reason`, or (None) abort the links with no close frame."""
        self._call(self._close_all(code, reason))

    async def _open(self) -> Server:
        server = await serve(
            self._handle,
            "127.0.0.1",
            self._port,
            compression=None,
            ping_interval=None,
            close_timeout=1.0,
            max_size=1024,
            max_queue=4,
        )
        self._port = int(next(iter(server.sockets)).getsockname()[1])
        return server

    async def _shutdown(self) -> None:
        await self._close_all(4004, "Server stopped")
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()

    async def _close_all(self, code: int | None, reason: str) -> None:
        connections = list(self._server.connections) if self._server is not None else []
        if code is None:
            for connection in connections:
                connection.transport.abort()
            return
        await asyncio.gather(*(connection.close(code, reason) for connection in connections))

    async def _handle(self, connection: ServerConnection) -> None:
        if len(self._clients) >= MAX_CLIENTS:
            await connection.close(1013, "too many clients")
            return
        route = self._route(connection.request.path if connection.request is not None else "")
        if isinstance(route, tuple):
            await connection.close(*route)
            return
        self._clients[connection] = route
        try:
            async for message in connection:
                if isinstance(message, str) and message.lower() == "getlastknownlocation":
                    await self._send_last_location(connection, route)
        except ConnectionClosed:
            pass
        finally:
            del self._clients[connection]

    async def _send_last_location(self, connection: ServerConnection, route: _Subscription) -> None:
        if route.gps and self._last_location is not None:
            await connection.send(json.dumps(self._last_location | {"lastKnowLocation": True}))

    def _route(self, resource: str) -> _Subscription | tuple[int, str]:
        """The app's `onOpen`: a subscription, or the (code, reason) it closes with."""
        parts = urllib.parse.urlsplit(resource)
        query = urllib.parse.parse_qs(parts.query, keep_blank_values=True)
        path = parts.path.lower()
        if path == "/sensor/connect":
            return self._single_sensor(query)
        if path == "/sensors/connect":
            return self._multiple_sensors(query)
        if path == "/gps":
            if not self._gps_permission:
                return 4009, "Location permission required. Please enable it in your device's App Settings."
            return _Subscription(gps=True)
        if path == "/touchscreen":
            return _Subscription()
        return 4002, "unsupported request"

    def _single_sensor(self, query: dict[str, list[str]]) -> _Subscription | tuple[int, str]:
        if "type" not in query:
            return 4003, "<type> param required"
        kind = query["type"][0]
        if not kind:
            return 4008, "No sensor specified"
        if kind.lower() not in self._sensors:
            return 4001, f"Sensor of type {kind} not found"
        return _Subscription(sensor_types=(kind.lower(),))

    def _multiple_sensors(self, query: dict[str, list[str]]) -> _Subscription | tuple[int, str]:
        if "types" not in query:
            return 4003, "<Types> parameter required"
        raw = query["types"][0]
        try:
            kinds = json.loads(raw)
        except ValueError:
            kinds = None
        if not isinstance(kinds, list) or not all(isinstance(kind, str) for kind in kinds):
            return 4006, f"Syntax error : {raw} is not valid JSON array"
        if len(kinds) == 1:
            return 4007, "At least two sensor types must be specified"
        if not kinds:
            return 4008, " No sensor specified"
        for kind in kinds:
            if kind.lower() not in self._sensors:
                return 4001, f"sensor of type {kind} not found"
        return _Subscription(sensor_types=tuple(kind.lower() for kind in kinds), tagged=True)

    def _broadcast(self, wants: _Wants, message: str | bytes | _Render) -> int:
        async def send() -> int:
            sent = 0
            for connection, sub in list(self._clients.items()):
                if wants(sub):
                    with contextlib.suppress(ConnectionClosed):
                        await connection.send(message(sub) if callable(message) else message)
                        sent += 1
            return sent

        return self._call(send())

    def _call(self, coroutine: Coroutine[object, object, R]) -> R:
        if self._loop is None:
            coroutine.close()
            raise DriverError("FakeSensorServer is not started")
        future = asyncio.run_coroutine_threadsafe(coroutine, self._loop)
        try:
            return future.result(timeout=CALL_TIMEOUT_S)
        except TimeoutError as error:
            future.cancel()
            raise DriverError(f"FakeSensorServer did not answer in {CALL_TIMEOUT_S} s") from error


def _float32(value: float) -> float:
    """The value as the app's `float` field holds it."""
    return float(np.float32(value))


def _nanos(time_s: float) -> int:
    """A clock time as Android's elapsed-realtime nanoseconds."""
    return round(time_s * 1e9)

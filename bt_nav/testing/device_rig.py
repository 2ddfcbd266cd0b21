"""A simulated robot behind fake devices: hardware files run end to end with no hardware.

The simulated robot drives on the pulses a `FakeIoioBoard` decodes and feeds the board its sonar
ranges, as `bt_nav.testing.sim_rig` does; what its GPS, compass and camera measure goes out through
fakes of the apps and receivers a hardware file names, each written from that device's public
protocol: a `FakeSensorServer` (the phone app's JSON over WebSocket), a `FakeNmeaStream` (NMEA over
TCP, with a GNSS compass's HDT or THS) and a `FakeMjpegServer` (a phone camera app's MJPEG over HTTP).
`bt-nav run MISSION --hardware FILE` then drives the simulated robot through the real drivers.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

from bt_nav.blackboard.sensors import SensorSnapshot
from bt_nav.clock import Clock, WallClock
from bt_nav.drivers.ioio import IoioConfig
from bt_nav.drivers.sim import SimDriver
from bt_nav.errors import DriverError
from bt_nav.testing.fake_ioio import FakeIoioBoard
from bt_nav.testing.sim_rig import step_on_board

if TYPE_CHECKING:
    from bt_nav.drivers.android_orientation import Mount
    from bt_nav.testing.fake_mjpeg import FakeMjpegServer
    from bt_nav.testing.fake_nmea import FakeNmeaStream
    from bt_nav.testing.fake_sensorserver import FakeSensorServer

log = logging.getLogger(__name__)


class DeviceFeed(Protocol):
    """Hands what the simulated robot measured on to one fake device."""

    def publish(self, snapshot: SensorSnapshot) -> None:
        """Send the snapshot's new readings (a reading already sent is not sent again)."""
        ...


class SensorServerFeed:
    """The simulated phone's fixes and magnetic compass as SensorServer's `/gps` and rotation vector."""

    def __init__(self, server: FakeSensorServer, mount: Mount = "upright") -> None:
        self._server = server
        self._mount: Mount = mount
        self._last_heading_s: float | None = None

    def publish(self, snapshot: SensorSnapshot) -> None:
        """A fresh fix as a location, a new compass reading as the rotation vector of the mount."""
        if snapshot.gps is not None and snapshot.gps.fresh:
            self._server.push_location(snapshot.gps.lat_deg, snapshot.gps.lon_deg, snapshot.gps.accuracy_m)
        heading = snapshot.heading
        if heading is not None and heading.time_s != self._last_heading_s:
            self._server.push_heading(heading.magnetic_deg, self._mount)
            self._last_heading_s = heading.time_s


class NmeaFeed:
    """The simulated robot's fixes as GGA + RMC and its true heading as HDT or THS, as a GNSS compass."""

    def __init__(self, stream: FakeNmeaStream, sentence: str = "HDT") -> None:
        self._stream = stream
        self._sentence = sentence
        self._last_heading_s: float | None = None

    def publish(self, snapshot: SensorSnapshot) -> None:
        """A fresh fix as one epoch's sentences, a new heading as the true-heading sentence."""
        if snapshot.gps is not None and snapshot.gps.fresh:
            self._stream.send_fix(snapshot.gps.lat_deg, snapshot.gps.lon_deg)
        heading = snapshot.heading
        if heading is not None and heading.time_s != self._last_heading_s:
            self._stream.send_heading(heading.true_deg, self._sentence)
            self._last_heading_s = heading.time_s


class MjpegFeed:
    """The simulated camera's frames as a phone camera app's MJPEG stream."""

    def __init__(self, server: FakeMjpegServer) -> None:
        self._server = server
        self._last_frame_s: float | None = None

    def publish(self, snapshot: SensorSnapshot) -> None:
        """A new camera frame, rendered and pushed to the stream's clients."""
        frame = snapshot.camera
        if frame is not None and frame.time_s != self._last_frame_s:
            self._server.push(frame.image_rgb)
            self._last_frame_s = frame.time_s


class SimulatedDevices:
    """Steps a simulated robot on a fake IOIO board's pulses and publishes its readings to fake devices.

    Args:
        sim: The simulated robot and world, on `clock`.
        board: The fake IOIO board (started) whose pulses drive the robot.
        feeds: The fake devices its readings go to.
        clock: The simulation's clock (default `WallClock`, as a robot's).
    """

    def __init__(
        self, sim: SimDriver, board: FakeIoioBoard, feeds: Sequence[DeviceFeed], clock: Clock | None = None
    ) -> None:
        self.sim = sim
        self._board = board
        self._config = IoioConfig(url=board.port)
        self._feeds = tuple(feeds)
        self._clock: Clock = clock if clock is not None else WallClock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def step(self) -> None:
        """Move the robot to now on the board's pulses; feed the board its sonars, the devices the rest."""
        snapshot = step_on_board(self.sim, self._board, self._config)
        for feed in self._feeds:
            feed.publish(snapshot)

    def start(self, rate_hz: float = 20.0) -> None:
        """Step at `rate_hz` in a thread until `stop()`."""
        self._thread = threading.Thread(target=self._run, args=(rate_hz,), name="device-rig", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop stepping (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def _run(self, rate_hz: float) -> None:
        next_s = self._clock.now()
        while not self._stop.is_set():
            try:
                self.step()
            except (OSError, DriverError) as error:  # a fake device gone: the robot's drivers see the loss
                log.warning("device rig: %s", error)
            next_s += 1.0 / rate_hz
            self._stop.wait(max(0.0, next_s - self._clock.now()))

"""CPU the robot's sensor sources add to a 10 Hz run: SensorServer, an NMEA GNSS compass, an MJPEG camera.

The fake devices run in a child process, streaming at the apps' rates; this process runs the sources'
client threads and a 10 Hz loop that reads them, as the control loop does. Its CPU time (every thread,
from `getrusage`) over the wall time is the share of a core; the same loop with no sources is the
baseline, measured alternately with each configuration in the same run. Figures are medians over the
runs; "added" is the median of the per-run differences from the baseline. Goal: under 5 % of a core.

Run: python benchmarks/sources_cpu.py [--runs 3] [--seconds 10]
"""

from __future__ import annotations

import argparse
import multiprocessing
import resource
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.synchronize import Event as EventType

import numpy as np

from bt_nav.drivers.sources import SensorSource

GOAL_PERCENT = 5.0
RATE_HZ = 10.0
FIX = (33.0340, -117.2815)
JPEG_QUALITY = 70
"""IP Webcam's default is 50; higher quality means larger frames, so this errs on the costly side."""


@dataclass(frozen=True)
class Setup:
    """One configuration: what the fake devices stream, and at what rates."""

    name: str
    rotation_hz: float = 0.0
    nmea_hz: float = 0.0
    camera_hz: float = 0.0
    camera_size: tuple[int, int] = (320, 240)


SETUPS = (
    Setup("SensorServer: 1 Hz fixes + 50 Hz rotation vector", rotation_hz=50.0),
    Setup("NMEA GNSS compass: GGA + RMC + HDT at 10 Hz", nmea_hz=10.0),
    Setup("MJPEG camera 320x240 at 15 fps", camera_hz=15.0),
    Setup("MJPEG camera 640x480 at 30 fps", camera_hz=30.0, camera_size=(640, 480)),
    Setup("paper robot: SensorServer + MJPEG 320x240 at 15 fps", rotation_hz=50.0, camera_hz=15.0),
)


def _serve(setup: Setup, ports: multiprocessing.Queue[tuple[int, int, int]], stop: EventType) -> None:
    """The child process: the fake devices, streaming until `stop` is set."""
    from bt_nav.testing.fake_mjpeg import FakeMjpegServer
    from bt_nav.testing.fake_nmea import FakeNmeaStream
    from bt_nav.testing.fake_sensorserver import FakeSensorServer

    frame = _scene(*setup.camera_size)
    phone, receiver, camera = (
        FakeSensorServer().start(),
        FakeNmeaStream().start(),
        FakeMjpegServer(quality=JPEG_QUALITY),
    )
    ports.put((phone.port, receiver.port, camera.port))
    streams: list[tuple[float, Callable[[], object]]] = [
        (1.0, lambda: phone.push_location(*FIX, accuracy_m=4.0)),
        (setup.rotation_hz, lambda: phone.push_heading(90.0, "upright")),
        (setup.nmea_hz, lambda: (receiver.send_fix(*FIX), receiver.send_heading(90.0, "HDT"))),
        (setup.camera_hz, lambda: camera.push(frame)),
    ]
    due = [time.monotonic()] * len(streams)
    while not stop.is_set():
        now = time.monotonic()
        for index, (rate_hz, push) in enumerate(streams):
            if rate_hz > 0 and now >= due[index]:
                push()
                due[index] += 1.0 / rate_hz
        time.sleep(0.002)
    phone.stop()
    receiver.stop()
    camera.stop()


def _scene(width: int, height: int) -> np.ndarray:
    """A camera-like frame: sky, a path's trapezoid on grass, and sensor noise.

    Pure noise compresses several times worse than a real scene, and JPEG decoding costs grow with the bytes.
    """
    rows, cols = np.mgrid[0:height, 0:width]
    image = np.empty((height, width, 3), np.float64)
    image[...] = (70.0, 140.0, 60.0)  # grass
    image[rows < height // 3] = (200.0, 210.0, 235.0)  # sky
    half_width = (rows - height // 3) * width / (1.5 * height)
    image[(rows >= height // 3) & (np.abs(cols - width / 2) < half_width)] = (150.0, 150.0, 145.0)  # path
    image += np.random.default_rng(0).normal(0.0, 6.0, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8)


def _sources(setup: Setup, ports: tuple[int, int, int]) -> list[SensorSource]:
    from bt_nav.drivers.nmea import NmeaGpsReader
    from bt_nav.drivers.opencv_camera import OpenCvCamera
    from bt_nav.drivers.sensorserver import SensorServerSource

    phone_port, receiver_port, camera_port = ports
    sources: list[SensorSource] = []
    if setup.rotation_hz:
        sources.append(SensorServerSource(f"ws://127.0.0.1:{phone_port}", gps=True, heading=True))
    if setup.nmea_hz:
        sources.append(NmeaGpsReader(f"socket://127.0.0.1:{receiver_port}"))
    if setup.camera_hz:
        sources.append(OpenCvCamera(f"http://127.0.0.1:{camera_port}/video"))
    return sources


def _cpu_percent(sources: list[SensorSource], seconds: float) -> tuple[float, int]:
    """Share of a core this process used over `seconds` of a 10 Hz loop reading `sources`; readings seen."""
    for source in sources:
        source.start()
    time.sleep(1.0)  # connected and streaming before the measurement starts
    seen = 0
    usage = resource.getrusage(resource.RUSAGE_SELF)
    cpu0, wall0 = usage.ru_utime + usage.ru_stime, time.monotonic()
    next_s = wall0
    while time.monotonic() - wall0 < seconds:
        for source in sources:
            readings = (source.latest_gps(), source.latest_heading(), source.latest_camera())
            seen += sum(reading is not None for reading in readings)
        next_s += 1.0 / RATE_HZ
        time.sleep(max(0.0, next_s - time.monotonic()))
    usage = resource.getrusage(resource.RUSAGE_SELF)
    cpu_s, wall_s = usage.ru_utime + usage.ru_stime - cpu0, time.monotonic() - wall0
    for source in sources:
        source.close()
    return 100.0 * cpu_s / wall_s, seen


def _measure(setup: Setup, seconds: float) -> tuple[float, float, int]:
    """(baseline %, with sources %, readings seen) with the fakes streaming in a child process."""
    context = multiprocessing.get_context("spawn")
    ports: multiprocessing.Queue[tuple[int, int, int]] = context.Queue()
    stop = context.Event()
    child = context.Process(target=_serve, args=(setup, ports, stop), daemon=True)
    child.start()
    try:
        addresses = ports.get(timeout=30.0)
        baseline, _ = _cpu_percent([], seconds)
        loaded, seen = _cpu_percent(_sources(setup, addresses), seconds)
    finally:
        stop.set()
        child.join(timeout=10.0)
    return baseline, loaded, seen


def main() -> None:
    """Print each configuration's CPU share against the no-source baseline."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    print(
        f"% of one core, 10 Hz reading loop, {args.seconds:g} s per measurement, median of {args.runs} runs"
    )
    print(f"{'sources':55s} {'baseline':>9s} {'with':>7s} {'added':>7s}  readings/s")
    for setup in SETUPS:
        runs = [_measure(setup, args.seconds) for _ in range(args.runs)]
        baseline = statistics.median(run[0] for run in runs)
        loaded = statistics.median(run[1] for run in runs)
        added = statistics.median(run[1] - run[0] for run in runs)
        rate = statistics.median(run[2] for run in runs) / args.seconds
        verdict = "ok" if added < GOAL_PERCENT else f"over the {GOAL_PERCENT:g} % goal"
        print(f"{setup.name:55s} {baseline:8.2f}% {loaded:6.2f}% {added:6.2f}%  {rate:9.1f}  {verdict}")


if __name__ == "__main__":
    main()

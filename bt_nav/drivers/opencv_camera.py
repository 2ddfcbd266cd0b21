"""Camera frames from anything OpenCV opens: a USB webcam, an MJPEG or RTSP stream, a video file.

`OpenCvCamera` is a `SensorSource` with a camera only. A reader thread grabs and decodes at the
camera's own rate (a file's at its frame rate) and keeps only the newest frame, resized to the road
follower's input and turned RGB, so `latest_camera()` hands over a ready frame and never blocks the
control tick. Streams and files go through OpenCV's FFMPEG backend (IP Webcam and DroidCam serve
`http://phone:8080/video`); a device index through the platform's camera backend.

Faults: when a read fails (the stream ended, errored or stayed silent for `read_timeout_s`), the held
frame is dropped at once, one line is logged, and the source is reopened with a doubling backoff
until it is back (one more line). A network stream that is not up at `start()` is waited for the same
way (a phone app may start after bt-nav); a missing file or device raises `DriverError` at once. A
file that reaches its end is a loss for good, unless `loop` rewinds it.
"""

from __future__ import annotations

import logging
import re
import threading
from pathlib import Path
from typing import Any, Literal

import cv2

from bt_nav.blackboard.sensors import CameraFrame, GpsFix
from bt_nav.clock import Clock, WallClock
from bt_nav.drivers.sources import RECONNECT_FIRST_S, RECONNECT_MAX_S, CompassReading
from bt_nav.errors import ConfigError, DriverError

log = logging.getLogger(__name__)

FOLLOWER_INPUT_SIZE = (160, 120)
"""Width x height the road follower segments: `SegmenterConfig`'s default, which the shipped
segmenter was trained at (the simulator's camera renders it, the lab's phone app sends it)."""
FILE_FPS_FALLBACK = 25.0
"""Frames per second a video file plays at when it does not say."""

Kind = Literal["device", "stream", "file"]
_URL = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*://")
_USERINFO = re.compile(r"(?<=://)[^/@]*@")


class OpenCvCamera:
    """A camera through OpenCV, read in a thread; only the newest frame is kept.

    Args:
        source: A device index (an int, or a string of digits), a URL (``rtsp://``, ``http://``
            MJPEG) or a video file's path.
        clock: Stamps each frame when decoded, and judges its age (default `WallClock`).
        size: Width x height frames are cut to (centred, to its aspect) and resized to (INTER_AREA); None
            keeps the camera's own.
        stale_after_s: A frame older than this is not returned (the rule of fixes); FollowSidewalk
            applies its own `max_frame_age_s` on top.
        loop: Rewind a video file at its end instead of losing it (bench tests).
        read_timeout_s: A stream or file silent this long is lost; also how long `close()` waits for
            a read (a device is read at its frame rate, by its own backend's timeout).
        open_timeout_s: How long one attempt to open a stream or file may take (an RTSP camera needs
            a key frame).
        backoff_s: First and longest wait between attempts to reopen, doubling from one to the other.

    Attributes:
        frames: Frames decoded so far.
        losses: Times the source was lost (a file's end included).
    """

    def __init__(
        self,
        source: str | int,
        *,
        clock: Clock | None = None,
        size: tuple[int, int] | None = FOLLOWER_INPUT_SIZE,
        stale_after_s: float = 1.0,
        loop: bool = False,
        read_timeout_s: float = 1.0,
        open_timeout_s: float = 5.0,
        backoff_s: tuple[float, float] = (RECONNECT_FIRST_S, RECONNECT_MAX_S),
    ) -> None:
        _check_options(size, stale_after_s, read_timeout_s, open_timeout_s, backoff_s)
        self._kind, self._target = source_kind(source)
        self.name = (
            f"camera {self._target}" if self._kind == "device" else _USERINFO.sub("***@", str(self._target))
        )
        """The source as logs and errors name it (a URL's user and password hidden)."""
        self._clock: Clock = clock if clock is not None else WallClock()
        self._size = size
        self._stale_after_s = stale_after_s
        self._loop = loop and self._kind == "file"
        self._timeouts_ms = (round(open_timeout_s * 1000), round(read_timeout_s * 1000))
        self._backoff_s = backoff_s
        self._pacer = WallClock()
        self._period_s = 0.0
        self._due_s = 0.0
        self._latest: CameraFrame | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.frames = 0
        self.losses = 0

    def start(self) -> None:
        """Open the source and start reading (a stream not up yet is waited for in the thread).

        Raises:
            DriverError: A file is missing or no video, or a device cannot be opened.
        """
        if self._thread is not None:
            return
        capture = None if self._kind == "stream" else self._open_now()
        self._thread = threading.Thread(
            target=self._run, args=(capture,), name=f"opencv {self.name}", daemon=True
        )
        self._thread.start()

    def latest_gps(self) -> GpsFix | None:
        """A camera gives no fix: always None."""
        return None

    def latest_heading(self) -> CompassReading | None:
        """A camera gives no heading: always None."""
        return None

    def latest_camera(self) -> CameraFrame | None:
        """The newest frame, decoded already; None with none, while the source is lost, or once stale."""
        frame = self._latest
        if frame is None or self._clock.now() - frame.time_s > self._stale_after_s:
            return None
        return frame

    def close(self) -> None:
        """Stop reading and release the source (idempotent, never raises; waits about `read_timeout_s`).

        A thread still inside an attempt to open a stream finishes it on its own, then releases it.
        """
        self._stop.set()
        self._latest = None
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=self._timeouts_ms[1] / 1000 + 0.2)

    def _open_now(self) -> Any:
        """Open a file or a device for `start()`, or raise saying why not."""
        if self._kind == "file" and not Path(str(self._target)).is_file():
            raise DriverError(f"{self.name}: no such video file")
        capture = self._open()
        if capture is None:
            what = (
                "cannot be opened (plugged in, and not in use?)" if self._kind == "device" else "is no video"
            )
            raise DriverError(f"{self.name}: {what}")
        return capture

    def _open(self) -> Any:
        """An opened `cv2.VideoCapture`, or None; a file's frame rate sets the reading pace."""
        if self._kind == "device":
            capture = cv2.VideoCapture(int(self._target))
        else:
            open_ms, read_ms = self._timeouts_ms
            params = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, open_ms, cv2.CAP_PROP_READ_TIMEOUT_MSEC, read_ms]
            capture = cv2.VideoCapture(str(self._target), cv2.CAP_FFMPEG, params)
        if not capture.isOpened():
            capture.release()
            return None
        if self._kind == "file":
            fps = capture.get(cv2.CAP_PROP_FPS)
            self._period_s = 1.0 / (fps if fps > 0 else FILE_FPS_FALLBACK)
        return capture

    def _run(self, capture: Any) -> None:
        """Read until closed: reopen a lost source with backoff, logging one line per loss and return."""
        wait_s, down = self._backoff_s[0], False
        while not self._stop.is_set():
            if capture is None:
                capture = self._open()
            if capture is not None and self._next_frame(capture):
                if down:
                    log.info("%s: camera %s", self.name, "up" if self.frames == 1 else "back")
                wait_s, down = self._backoff_s[0], False
                continue
            self._latest = None
            if capture is not None:
                capture.release()
                capture = None
            if self._stop.is_set():
                break
            if not down:
                if self.frames or self._kind == "file":
                    self.losses += 1
                log.warning("%s: %s", self.name, self._loss_reason())
                down = True
            if self._kind == "file" or self._stop.wait(wait_s):
                break
            wait_s = min(2.0 * wait_s, self._backoff_s[1])
        if capture is not None:
            capture.release()

    def _loss_reason(self) -> str:
        """The log line's words for a source that failed (never up yet, ended, or lost)."""
        if self._kind == "file":
            return "camera lost: the video file ended"
        if self.frames == 0:
            return "camera not up yet; retrying"
        return "camera lost (stream ended, failed or silent); reopening"

    def _next_frame(self, capture: Any) -> bool:
        """Grab, decode, resize and keep one frame (a file paced at its frame rate); False if none came."""
        if self._period_s:
            if self._stop.wait(max(0.0, self._due_s - self._pacer.now())):
                return False
            self._due_s = max(self._due_s, self._pacer.now()) + self._period_s
        ok, bgr = capture.read()
        if not ok and self._loop:
            capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, bgr = capture.read()
        if not ok or bgr is None:
            return False
        time_s = self._clock.now()
        if self._size is not None and (bgr.shape[1], bgr.shape[0]) != self._size:
            bgr = cv2.resize(_centre_crop(bgr, self._size), self._size, interpolation=cv2.INTER_AREA)
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        rgb.flags.writeable = False
        self.frames += 1
        if not self._stop.is_set():
            self._latest = CameraFrame(rgb, time_s)
        return True


def _centre_crop(image: Any, size: tuple[int, int]) -> Any:
    """The largest centred part of `image` with the aspect of `size`.

    A 16:9 webcam is cut, not squashed, to the follower's 4:3, so the road keeps the shape it had in training.
    """
    height, width = image.shape[:2]
    want = size[0] / size[1]
    if width > round(height * want):
        cut = (width - round(height * want)) // 2
        return image[:, cut : width - cut]
    if height > round(width / want):
        cut = (height - round(width / want)) // 2
        return image[cut : height - cut]
    return image


def source_kind(source: str | int) -> tuple[Kind, str | int]:
    """What a source names: a device index (an int or all digits), a URL (``scheme://``), else a file."""
    if isinstance(source, int) or source.strip().isdigit():
        return "device", int(source)
    return ("stream" if _URL.match(source) else "file"), source


def _check_options(
    size: tuple[int, int] | None,
    stale_after_s: float,
    read_timeout_s: float,
    open_timeout_s: float,
    backoff_s: tuple[float, float],
) -> None:
    """Refuse options that cannot work, naming the option and the value."""
    if size is not None and not (len(size) == 2 and min(size) > 0):
        raise ConfigError(f"Expected `size` (width, height) > 0, actually: {size}")
    for name, value in (
        ("stale_after_s", stale_after_s),
        ("read_timeout_s", read_timeout_s),
        ("open_timeout_s", open_timeout_s),
    ):
        if not value > 0:
            raise ConfigError(f"Expected `{name}` > 0, actually: {value}")
    if not 0 < backoff_s[0] <= backoff_s[1]:
        raise ConfigError(
            f"Expected `backoff_s` (first, longest) with 0 < first <= longest, actually: {backoff_s}"
        )

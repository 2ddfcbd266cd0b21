"""OpenCvCamera against a real MJPEG-over-HTTP server and real video files: frames, staleness, faults."""

from __future__ import annotations

import itertools
import logging
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
import pytest

from bt_nav.clock import SimClock, WallClock
from bt_nav.drivers.opencv_camera import FOLLOWER_INPUT_SIZE, OpenCvCamera, source_kind
from bt_nav.errors import ConfigError, DriverError
from bt_nav.testing.fake_mjpeg import FakeMjpegServer
from bt_nav.testing.polling import wait_for

Image = npt.NDArray[np.uint8]
Opener = Callable[..., OpenCvCamera]
FAST = (0.05, 0.2)
"""A reopening backoff short enough for tests."""
RED, GREEN, BLUE = (220, 30, 30), (30, 200, 40), (40, 40, 210)
LOGGER = "bt_nav.drivers.opencv_camera"


def pattern(grey: int = 128, size: tuple[int, int] = (640, 480)) -> Image:
    """Red, green and blue quadrants and a `grey` one (bottom right), textured like a camera's frame."""
    width, height = size
    image = np.empty((height, width, 3), dtype=np.int16)
    image[: height // 2, : width // 2] = RED
    image[: height // 2, width // 2 :] = GREEN
    image[height // 2 :, : width // 2] = BLUE
    image[height // 2 :, width // 2 :] = grey
    image += np.random.default_rng(grey).integers(-6, 7, image.shape, dtype=np.int16)
    return np.clip(image, 0, 255).astype(np.uint8)


def quadrants(image: Image) -> list[Image]:
    """Mean colour of the middle of each quadrant: top left, top right, bottom left, bottom right."""
    height, width, _ = image.shape
    rows, cols = (
        (slice(height // 8, 3 * height // 8), slice(5 * height // 8, 7 * height // 8)),
        (
            slice(width // 8, 3 * width // 8),
            slice(5 * width // 8, 7 * width // 8),
        ),
    )
    return [image[r, c].reshape(-1, 3).mean(axis=0) for r in rows for c in cols]


def grey_of(camera: OpenCvCamera) -> float | None:
    """The bottom-right quadrant's grey level of the camera's frame, or None without one."""
    frame = camera.latest_camera()
    return None if frame is None else float(quadrants(frame.image_rgb)[3].mean())


def near(value: float | None, target: float, tolerance: float = 6.0) -> bool:
    return value is not None and abs(value - target) <= tolerance


def messages(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [record.getMessage() for record in caplog.records if record.name == LOGGER]


def write_video(path: Path, greys: list[int], fps: float = 30.0) -> Path:
    """An MJPG .avi of one patterned frame per grey level."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (320, 240))
    assert writer.isOpened()
    for grey in greys:
        writer.write(cv2.cvtColor(pattern(grey, (320, 240)), cv2.COLOR_RGB2BGR))
    writer.release()
    return path


@pytest.fixture
def server() -> Iterator[FakeMjpegServer]:
    fake = FakeMjpegServer()
    yield fake
    fake.stop()


@pytest.fixture
def opened() -> Iterator[Opener]:
    """Makes and starts cameras, and closes every one of them after the test."""
    cameras: list[OpenCvCamera] = []

    def open_camera(source: str | int, **options: Any) -> OpenCvCamera:
        camera = OpenCvCamera(source, **{"backoff_s": FAST, "read_timeout_s": 0.3, **options})
        cameras.append(camera)
        camera.start()
        return camera

    yield open_camera
    for camera in cameras:
        camera.close()


@pytest.fixture(autouse=True)
def camera_log(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger=LOGGER)


def test_the_default_size_is_what_the_shipped_segmenter_reads() -> None:
    from bt_nav.behaviours.follow_sidewalk import shipped_model
    from bt_nav.policies.checkpoint import load_checkpoint
    from bt_nav.policies.segmentation import CHECKPOINT_KIND, SegmenterConfig

    config, _ = load_checkpoint(shipped_model("segmenter.pt"), CHECKPOINT_KIND, SegmenterConfig)
    assert (config.width, config.height) == FOLLOWER_INPUT_SIZE


def test_sources_are_told_apart() -> None:
    assert source_kind(0) == ("device", 0)
    assert source_kind("2") == ("device", 2)
    assert source_kind("http://phone:8080/video") == ("stream", "http://phone:8080/video")
    assert source_kind("rtsp://cam/live") == ("stream", "rtsp://cam/live")
    assert source_kind("runs/park.avi") == ("file", "runs/park.avi")


def test_bad_options_are_refused() -> None:
    with pytest.raises(ConfigError, match="stale_after_s"):
        OpenCvCamera(0, stale_after_s=0.0)
    with pytest.raises(ConfigError, match="backoff_s"):
        OpenCvCamera(0, backoff_s=(2.0, 1.0))


def test_frames_arrive_resized_in_rgb(server: FakeMjpegServer, opened: Opener) -> None:
    server.push(pattern(grey=90))
    camera = opened(server.url)
    assert wait_for(camera.latest_camera)
    frame = camera.latest_camera()
    assert frame is not None
    assert frame.image_rgb.shape == (FOLLOWER_INPUT_SIZE[1], FOLLOWER_INPUT_SIZE[0], 3)
    assert frame.image_rgb.dtype == np.uint8
    for seen, expected in zip(quadrants(frame.image_rgb), (RED, GREEN, BLUE, (90, 90, 90)), strict=True):
        assert np.abs(seen - expected).max() < 12, (seen, expected)
    assert camera.latest_gps() is None and camera.latest_heading() is None


def test_size_none_keeps_the_cameras_own(server: FakeMjpegServer, opened: Opener) -> None:
    server.push(pattern())
    camera = opened(server.url, size=None)
    assert wait_for(camera.latest_camera)
    frame = camera.latest_camera()
    assert frame is not None and frame.image_rgb.shape == (480, 640, 3)


def test_only_the_newest_frame_is_kept(server: FakeMjpegServer, opened: Opener) -> None:
    server.push(pattern(grey=10))
    camera = opened(server.url)
    assert wait_for(lambda: near(grey_of(camera), 10))
    for grey in range(40, 240, 25):
        server.push(pattern(grey))
    assert wait_for(lambda: near(grey_of(camera), 240 - 25))
    assert camera.frames <= 1 + len(range(40, 240, 25))


def test_frames_are_decoded_on_the_reader_thread(
    server: FakeMjpegServer, opened: Opener, monkeypatch: pytest.MonkeyPatch
) -> None:
    resized_on: list[threading.Thread] = []
    resize = cv2.resize

    def recording_resize(*args: Any, **kwargs: Any) -> Any:
        resized_on.append(threading.current_thread())
        return resize(*args, **kwargs)

    monkeypatch.setattr(cv2, "resize", recording_resize)
    server.push(pattern())
    camera = opened(server.url)
    assert wait_for(camera.latest_camera)
    frame = camera.latest_camera()
    wall = WallClock()
    began = wall.now()
    answers = [camera.latest_camera() for _ in range(1000)]
    assert wall.now() - began < 0.05
    assert all(answer is frame for answer in answers)
    assert resized_on and threading.main_thread() not in resized_on
    assert frame is not None and not frame.image_rgb.flags.writeable


def test_a_stale_frame_is_not_returned(server: FakeMjpegServer, opened: Opener) -> None:
    clock = SimClock(100.0)
    server.push(pattern(grey=50))
    camera = opened(server.url, clock=clock, stale_after_s=0.5)
    assert wait_for(camera.latest_camera)
    frame = camera.latest_camera()
    assert frame is not None and frame.time_s == 100.0
    clock.advance(0.5)
    assert camera.latest_camera() is frame
    clock.advance(0.01)
    assert camera.latest_camera() is None
    server.push(pattern(grey=150))
    assert wait_for(camera.latest_camera)
    newer = camera.latest_camera()
    assert newer is not None and newer.time_s == 100.51


def test_a_dropped_stream_is_lost_at_once_and_comes_back(
    server: FakeMjpegServer, opened: Opener, caplog: pytest.LogCaptureFixture
) -> None:
    server.push(pattern())
    camera = opened(server.url)
    assert wait_for(camera.latest_camera)
    server.drop_connections()
    assert wait_for(lambda: camera.latest_camera() is None, timeout_s=0.2)
    assert wait_for(camera.latest_camera)
    lines = messages(caplog)
    assert len(lines) == 2, lines
    assert "camera lost" in lines[0] and server.url in lines[0]
    assert "camera back" in lines[1]
    assert camera.losses == 1


def test_a_stream_down_for_a_while_logs_one_loss_and_one_return(
    server: FakeMjpegServer, opened: Opener, caplog: pytest.LogCaptureFixture
) -> None:
    server.push(pattern())
    camera = opened(server.url)
    assert wait_for(camera.latest_camera)
    server.stop()
    assert wait_for(lambda: camera.latest_camera() is None, timeout_s=0.2)
    threading.Event().wait(0.5)  # several refused attempts to reopen, each silent
    assert camera.latest_camera() is None
    again = FakeMjpegServer(port=server.port)
    try:
        again.push(pattern())
        assert wait_for(camera.latest_camera)
        lines = messages(caplog)
    finally:
        again.stop()
    assert len(lines) == 2 and "camera lost" in lines[0] and "camera back" in lines[1], lines


def test_a_stream_not_up_at_start_is_waited_for(opened: Opener, caplog: pytest.LogCaptureFixture) -> None:
    probe = FakeMjpegServer()
    port, url = probe.port, probe.url
    probe.stop()
    camera = opened(url)
    assert wait_for(lambda: messages(caplog))
    assert camera.latest_camera() is None
    later = FakeMjpegServer(port=port)
    try:
        later.push(pattern())
        assert wait_for(camera.latest_camera)
        lines, losses = messages(caplog), camera.losses
    finally:
        later.stop()
    assert len(lines) == 2 and "not up yet" in lines[0] and "camera up" in lines[1], lines
    assert losses == 0


def test_a_video_file_plays_and_its_end_is_a_loss(
    tmp_path: Path, opened: Opener, caplog: pytest.LogCaptureFixture
) -> None:
    greys = [20, 60, 100, 140, 180, 220]
    camera = opened(str(write_video(tmp_path / "park.avi", greys)))
    seen: list[float] = []

    def ended() -> bool:
        grey = grey_of(camera)
        if grey is not None and not (seen and near(seen[-1], grey)):
            seen.append(grey)
        return camera.losses == 1

    assert wait_for(ended)
    assert camera.latest_camera() is None
    assert camera.frames == len(greys)
    assert len(seen) >= 2 and all(a < b for a, b in itertools.pairwise(seen))
    lines = messages(caplog)
    assert len(lines) == 1 and "video file ended" in lines[0], lines


def test_a_looped_video_file_rewinds(tmp_path: Path, opened: Opener) -> None:
    greys = [30, 130, 230]
    camera = opened(str(write_video(tmp_path / "loop.avi", greys, fps=60.0)), loop=True)
    assert wait_for(lambda: camera.frames >= 3 * len(greys))
    assert camera.losses == 0 and camera.latest_camera() is not None


def test_a_missing_file_is_refused_by_name(tmp_path: Path) -> None:
    missing = tmp_path / "nothere.avi"
    with pytest.raises(DriverError, match=r"nothere\.avi: no such video file"):
        OpenCvCamera(str(missing)).start()


def test_a_file_that_is_no_video_is_refused(tmp_path: Path) -> None:
    junk = tmp_path / "notes.avi"
    junk.write_text("not a video")
    with pytest.raises(DriverError, match=r"notes\.avi: is no video"):
        OpenCvCamera(str(junk)).start()


def test_close_is_quick_idempotent_and_drops_the_frame(server: FakeMjpegServer) -> None:
    server.push(pattern())
    camera = OpenCvCamera(server.url, read_timeout_s=0.3)
    camera.start()
    assert wait_for(camera.latest_camera)
    wall = WallClock()
    began = wall.now()
    camera.close()  # the reader is inside a read that waits for the next frame
    camera.close()
    assert wall.now() - began < 0.6
    assert camera.latest_camera() is None
    assert wait_for(lambda: server.clients == 0)


def test_a_wide_frame_is_cut_to_the_followers_aspect_not_squashed() -> None:
    from bt_nav.drivers.opencv_camera import _centre_crop

    wide = np.zeros((90, 160, 3), np.uint8)
    wide[:, 20:140] = 255  # the middle 4:3 part is white, the sides black
    cut = _centre_crop(wide, (160, 120))
    assert cut.shape[:2] == (90, 120) and cut.min() == 255
    tall = np.zeros((200, 120, 3), np.uint8)
    assert _centre_crop(tall, (160, 120)).shape[:2] == (90, 120)

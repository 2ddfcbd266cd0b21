"""Phone links: the lab app's protocol against a fake phone, and the bt_nav bridge protocol."""

from __future__ import annotations

import logging
import struct
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from bt_nav.clock import SimClock
from bt_nav.drivers import phone
from bt_nav.drivers.sources import CompassReading
from bt_nav.errors import DriverError, DriverTimeout
from bt_nav.testing.fake_phone import FakeBridgePhone, FakeLabPhone, encode_argb
from bt_nav.testing.polling import wait_for

TOKEN = "s3cret-token"
PROTOCOL_DOC = Path(__file__).parents[1] / "docs" / "phone_protocol.md"


# --- the lab's app ---------------------------------------------------------------------------


def test_lab_handshake_bytes() -> None:
    settings = phone.LabSettings(1600, 7, 1450, 1000)
    assert phone.encode_lab_handshake("abc", settings) == b"abc" + struct.pack(">iiii", 1600, 7, 1450, 1000)
    assert phone.encode_lab_step(-1, 1425) == b"\xff\xff\xff\xff\x00\x00\x05\x91"
    with pytest.raises(DriverError, match="3-character"):
        phone.encode_lab_handshake("abcd", settings)


def test_argb_frames_decode_to_rgb() -> None:
    image = np.arange(120 * 160 * 3, dtype=np.uint32).astype(np.uint8).reshape(120, 160, 3)
    frame = phone.decode_argb_frame(encode_argb(image), 160, 120, 3.0)
    assert frame.image_rgb.shape == (120, 160, 3)
    np.testing.assert_array_equal(frame.image_rgb, image)
    with pytest.raises(DriverError, match="76800"):
        phone.decode_argb_frame(b"\x00" * 10, 160, 120, 0.0)


@pytest.fixture
def lab_phone() -> Iterator[FakeLabPhone]:
    fake = FakeLabPhone(password="abc").start()
    yield fake
    fake.close()


def test_lab_protocol_steps_and_refresh(lab_phone: FakeLabPhone) -> None:
    settings = phone.LabSettings(speed_pulse_us=1650, starting_step=3, move_period_ms=5)
    client = phone.LabPhoneClient("127.0.0.1", "abc", settings, port=lab_phone.port)
    try:
        first = client.connect()
        assert first.image_rgb.shape == (120, 160, 3)
        assert tuple(first.image_rgb[0, 0]) == (255, 128, 7)  # step -1 mod 256
        assert tuple(client.step(1425).image_rgb[5, 5]) == (3, 128, 7)
        assert tuple(client.step(1600).image_rgb[5, 5]) == (4, 128, 7)
        assert tuple(client.refresh().image_rgb[5, 5]) == (255, 128, 7)
        assert client.next_step == 5
    finally:
        client.close()
    assert lab_phone.settings == settings
    assert lab_phone.steps == [(3, 1425), (4, 1600), (-1, 1500)]


def test_lab_wrong_password_is_a_driver_error(lab_phone: FakeLabPhone) -> None:
    client = phone.LabPhoneClient("127.0.0.1", "xyz", port=lab_phone.port, timeout_s=1.0)
    with pytest.raises(DriverError, match="while reading the first frame"):
        client.connect()
    client.close()


def test_lab_unexpected_step_times_out_naming_it(lab_phone: FakeLabPhone) -> None:
    client = phone.LabPhoneClient("127.0.0.1", "abc", port=lab_phone.port, timeout_s=0.2)
    try:
        client.connect()
        lab_phone.steps_done = 9  # out of step with the laptop: the phone ignores step 0
        with pytest.raises(DriverTimeout, match="frame of step 0"):
            client.step(1500)
    finally:
        client.close()


# --- the bridge protocol ---------------------------------------------------------------------


def test_bridge_round_trip_split_at_every_byte() -> None:
    messages: list[phone.BridgeMessage] = [
        phone.BridgeHello(TOKEN),
        phone.BridgeGps(33.64, -117.84, 4.5),
        phone.BridgeHeading(271.5),
        phone.BridgeCamera(2, 1, b"\x01\x02\x03\x04\x05\x06"),
    ]
    stream = b"".join(phone.encode_bridge(m) for m in messages)
    parser = phone.BridgeParser(max_payload_bytes=64)
    out = [m for i in range(len(stream)) for m in parser.feed(stream[i : i + 1])]
    assert out == messages
    assert parser.buffered == 0


def test_bridge_header_layout() -> None:
    assert phone.encode_bridge(phone.BridgeHeading(90.0)) == (
        b"BTNV\x01\x03\x00\x00\x00\x00\x00\x04" + struct.pack(">f", 90.0)
    )


@pytest.mark.parametrize(
    ("frame", "reason"),
    [
        (b"XXXX\x01\x02\x00\x00\x00\x00\x00\x00", "magic"),
        (b"BTNV\x02\x02\x00\x00\x00\x00\x00\x00", "version"),
        (b"BTNV\x01\x09\x00\x00\x00\x00\x00\x00", "unknown message type 9"),
        (b"BTNV\x01\x04\x00\x00\xff\xff\xff\xff", "exceeds the limit"),
        (b"BTNV\x01\x02\x00\x00\x00\x00\x00\x03abc", "bad GPS payload"),
        (phone.encode_bridge(phone.BridgeCamera(4, 4, b"\x00" * 5)), "pixel bytes"),
        (b"BTNV\x01\x01\x00\x00\x00\x00\x00\x00", "token of 0 bytes"),
    ],
)
def test_bridge_rejects_malformed_frames(frame: bytes, reason: str) -> None:
    parser = phone.BridgeParser(max_payload_bytes=1024)
    with pytest.raises(DriverError, match=reason):
        parser.feed(frame)
    with pytest.raises(DriverError):  # the stream stays rejected
        parser.feed(phone.encode_bridge(phone.BridgeHeading(1.0)))
    assert parser.buffered == 0


def test_oversize_length_is_refused_before_buffering_the_payload() -> None:
    parser = phone.BridgeParser(max_payload_bytes=100)
    header = b"BTNV\x01\x04\x00\x00" + struct.pack(">I", 10_000)
    with pytest.raises(DriverError, match="exceeds"):
        parser.feed(header + b"\x00" * 10_000)
    assert parser.buffered == 0


@pytest.fixture
def bridge() -> Iterator[phone.PhoneBridge]:
    server = phone.PhoneBridge(phone.PhoneBridgeConfig(token=TOKEN, port=0), clock=SimClock(5.0))
    server.start()
    yield server
    server.close()


def test_bridge_binds_to_loopback_by_default(bridge: phone.PhoneBridge) -> None:
    assert bridge.address[0] == "127.0.0.1"


def test_bridge_exposes_latest_fix_heading_and_frame(bridge: phone.PhoneBridge) -> None:
    client = FakeBridgePhone(bridge.address, TOKEN)
    image = np.zeros((120, 160, 3), dtype=np.uint8)
    image[..., 2] = 200
    try:
        client.send_gps(33.6456, -117.8428, 3.5)
        client.send_heading(-10.0)
        client.send_camera(image)
        assert wait_for(lambda: bridge.latest_camera() is not None)
        fix = bridge.latest_gps()
        heading = bridge.latest_heading()
        frame = bridge.latest_camera()
    finally:
        client.close()
    assert fix is not None and (fix.lat_deg, fix.lon_deg, fix.accuracy_m) == (33.6456, -117.8428, 3.5)
    assert fix.time_s == 5.0 and fix.fresh
    assert heading is not None and heading == CompassReading(350.0, "magnetic", 5.0)
    assert frame is not None
    np.testing.assert_array_equal(frame.image_rgb, image)


@pytest.mark.parametrize(
    ("token", "first", "reason"),
    [
        ("wrong-token!", b"", "bad token"),
        (None, phone.encode_bridge(phone.BridgeHeading(1.0)), "before HELLO"),
        (TOKEN, b"BTNV\x01\x04\x00\x00\x7f\xff\xff\xff", "exceeds the limit"),
    ],
)
def test_bridge_drops_bad_peers_with_a_logged_error(
    bridge: phone.PhoneBridge,
    caplog: pytest.LogCaptureFixture,
    token: str | None,
    first: bytes,
    reason: str,
) -> None:
    with caplog.at_level(logging.ERROR):
        client = FakeBridgePhone(bridge.address, token)
        if first:
            client.send_raw(first)
        assert client.closed_by_peer()
        client.close()
        assert wait_for(lambda: bridge.errors == 1)
    assert any(reason in record.getMessage() for record in caplog.records)
    assert bridge.latest_heading() is None


def test_bridge_stale_fix_is_marked() -> None:
    clock = SimClock()
    server = phone.PhoneBridge(phone.PhoneBridgeConfig(token=TOKEN, port=0), clock=clock)
    server.start()
    try:
        client = FakeBridgePhone(server.address, TOKEN)
        client.send_gps(1.0, 2.0)
        assert wait_for(lambda: server.latest_gps() is not None)
        clock.advance(3.0)  # the session goes on (silence_timeout_s is 5 s); its fix ages
        fix = server.latest_gps()
        assert fix is not None and not fix.fresh
        client.close()
        assert wait_for(lambda: server.latest_gps() is None)  # the session's end drops it
    finally:
        server.close()


def test_protocol_doc_matches_the_code() -> None:
    text = PROTOCOL_DOC.read_text()
    examples: list[phone.BridgeMessage] = [
        phone.BridgeHello(TOKEN),
        phone.BridgeGps(33.0337, -117.281, 4.0),
        phone.BridgeHeading(312.5),
        phone.BridgeCamera(2, 1, bytes([255, 0, 0, 0, 0, 255])),
    ]
    for message in examples:
        assert phone.encode_bridge(message).hex(" ") in text, message
    defaults = phone.PhoneBridgeConfig(token=TOKEN)
    for name in (
        "port",
        "max_payload_bytes",
        "hello_timeout_s",
        "max_pending",
        "silence_timeout_s",
        "stale_after_s",
    ):
        assert f"| `{name}` | {getattr(defaults, name)} |" in text, name
    assert f"{phone.HELLO_LIMIT_BYTES} bytes" in text
    assert f"accuracy outside [0, {phone.MAX_ACCURACY_M:g}] m" in text

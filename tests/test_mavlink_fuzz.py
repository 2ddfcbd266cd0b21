"""Property tests of the MAVLink input path: arbitrary bytes, corrupt frames and hostile field values.

The decoder never raises and holds at most one frame; after any garbage, clean frames are decoded
again. Valid frames with any field values the format allows (latitude 200°, NaN yaw, a heading of
400°, a range beyond its sensor's maximum) never raise and never yield an out-of-range reading. A
live driver fed all of it by its vehicle keeps its readings in range and keeps driving. The `ci`
profile (tests/fuzzing.py) runs the same examples every time; known failures are `@example`s.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from typing import Any

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from bt_nav.blackboard.sensors import GpsFix, SonarRanges
from bt_nav.drivers.mavlink_config import MavlinkConfig
from bt_nav.drivers.mavlink_decoder import MavlinkDecoder
from bt_nav.drivers.mavlink_state import VehicleState
from bt_nav.drivers.mavlink_vehicle import MavlinkVehicle
from bt_nav.drivers.sources import CompassReading
from bt_nav.testing.fake_ardupilot import FakeArduPilotRover
from bt_nav.testing.fake_ardupilot_body import KinematicBody
from bt_nav.testing.fake_ardupilot_model import RoverAutopilot
from bt_nav.testing.polling import wait_for
from tests.fuzzing import examples

MAX_FRAME_BYTES = 280
"""MAVLink 2: 10 header + 255 payload + 2 CRC + 13 signature bytes."""
READ_TYPES = (
    mavlink.MAVLink_heartbeat_message,
    mavlink.MAVLink_global_position_int_message,
    mavlink.MAVLink_gps_raw_int_message,
    mavlink.MAVLink_vfr_hud_message,
    mavlink.MAVLink_attitude_message,
    mavlink.MAVLink_distance_sensor_message,
    mavlink.MAVLink_rc_channels_message,
    mavlink.MAVLink_command_ack_message,
    mavlink.MAVLink_statustext_message,
    mavlink.MAVLink_autopilot_version_message,
)
"""Every message the driver reads a field of."""
ENCODER = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
MARKERS = itertools.count()


def frame(message: Any) -> bytes:
    """A message framed by the vehicle (system 1, component 1)."""
    return bytes(message.pack(ENCODER))


ROVER_HEARTBEAT = frame(
    mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_GROUND_ROVER,
        mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
        129,
        0,
        mavlink.MAV_STATE_ACTIVE,
        3,
    )
)
GOOD_POSITION = mavlink.MAVLink_global_position_int_message(
    0, 330_340_000, -1_172_815_000, 0, 0, 0, 0, 0, 9000
)
GOOD_GPS = mavlink.MAVLink_gps_raw_int_message(
    0, 3, 330_340_000, -1_172_815_000, 0, 120, 0, 0, 0, 12, 0, 1500, 0, 0, 0, 0
)
GOOD_RANGES = [
    mavlink.MAVLink_distance_sensor_message(0, 20, 700, 150, 1, index, orientation, 0)
    for index, orientation in enumerate((7, 0, 1))  # YAW_315, NONE, YAW_45
]
BASELINE = ROVER_HEARTBEAT + b"".join(frame(m) for m in (GOOD_POSITION, GOOD_GPS, *GOOD_RANGES))
"""A vehicle with a fix, a heading and three rangefinders, before the hostile frames change any of it."""


def _scalar(kind: str) -> st.SearchStrategy[Any]:
    if kind in ("float", "double"):
        return st.floats(width=32 if kind == "float" else 64)
    bits = int(kind.removeprefix("u").removeprefix("int").removesuffix("_t"))
    if kind.startswith("u"):
        return st.integers(0, 2**bits - 1)
    return st.integers(-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)


def any_fields(message_type: Any) -> st.SearchStrategy[Any]:
    """A message of this type with each field anywhere in its wire type's range."""
    lengths = dict(zip(message_type.ordered_fieldnames, message_type.array_lengths, strict=True))
    parts: list[st.SearchStrategy[Any]] = []
    for name, kind in zip(message_type.fieldnames, message_type.fieldtypes, strict=True):
        size = lengths[name]
        if kind == "char":
            parts.append(st.binary(max_size=size))
        elif size:
            parts.append(st.lists(_scalar(kind), min_size=size, max_size=size))
        else:
            parts.append(_scalar(kind))
    return st.tuples(*parts).map(lambda values: message_type(*values))


hostile_messages = st.one_of(*(any_fields(message_type) for message_type in READ_TYPES))
hostile_frames = hostile_messages.map(frame)
bad_crc_frames = st.tuples(hostile_frames, st.integers(0, 1000), st.integers(1, 255)).map(
    lambda args: _flip(*args)
)
cut_frames = st.tuples(hostile_frames, st.integers(1, 1000)).map(
    lambda args: args[0][: args[1] % len(args[0])]
)
stream_pieces = st.lists(
    st.one_of(st.binary(max_size=300), hostile_frames, bad_crc_frames, cut_frames), min_size=1, max_size=8
)
live_pieces = st.lists(
    st.one_of(
        st.binary(max_size=300),
        st.one_of(*(any_fields(t) for t in READ_TYPES if t is not mavlink.MAVLink_heartbeat_message)).map(
            frame
        ),
        bad_crc_frames,
        cut_frames,
    ),
    min_size=1,
    max_size=8,
)
"""As `stream_pieces` but no valid HEARTBEAT: one saying "disarmed" is a takeover, and ends the driving."""


def _flip(data: bytes, at: int, mask: int) -> bytes:
    """The frame with one byte after its start marker changed (a bad CRC, or a lie in its header)."""
    index = 1 + at % (len(data) - 1)
    return data[:index] + bytes([data[index] ^ mask]) + data[index + 1 :]


def assert_in_range(fix: GpsFix | None, heading: CompassReading | None, sonar: SonarRanges | None) -> None:
    """Each reading, if any, within what it means."""
    if fix is not None:
        assert -90.0 <= fix.lat_deg <= 90.0 and -180.0 <= fix.lon_deg <= 180.0
        assert (fix.lat_deg, fix.lon_deg) != (0.0, 0.0)
        assert math.isfinite(fix.accuracy_m) and 0.0 < fix.accuracy_m <= 10_000.0
    if heading is not None:
        assert math.isfinite(heading.heading_deg) and 0.0 <= heading.heading_deg < 360.0
        assert heading.north == "true"
    if sonar is not None:
        for range_m in (sonar.left_m, sonar.centre_m, sonar.right_m):
            assert range_m == math.inf or 0.0 < range_m < 655.35


@settings(max_examples=examples(300))
@given(st.lists(st.binary(max_size=600), max_size=8))
@example([b"\xfd\xff" + b"\x00" * 300])  # a v2 header claiming a 255-byte payload, then zeros
@example([b"\xfe" * 600])  # v1 start markers and nothing else
def test_the_decoder_survives_arbitrary_bytes(chunks: list[bytes]) -> None:
    decoder = MavlinkDecoder()
    for chunk in chunks:
        for message in decoder.feed(chunk):
            assert message.get_msgId() >= 0
        assert decoder.buffered <= MAX_FRAME_BYTES


@settings(max_examples=examples(200))
@given(stream_pieces)
def test_after_any_garbage_clean_frames_are_decoded_again(pieces: list[bytes]) -> None:
    decoder = MavlinkDecoder()
    for piece in pieces:
        decoder.feed(piece)
    decoded = [len(decoder.feed(ROVER_HEARTBEAT)) for _ in range(40)]  # 840 bytes, over three frames' worth
    first = decoded.index(1) if 1 in decoded else len(decoded)
    assert first < 30 and all(count == 1 for count in decoded[first:])


@settings(max_examples=examples(400))
@given(st.lists(hostile_messages, min_size=1, max_size=12), st.floats(0.0, 1e6))
@example([mavlink.MAVLink_global_position_int_message(0, 2_000_000_000, 0, 0, 0, 0, 0, 0, 36000)], 1.0)
@example([mavlink.MAVLink_global_position_int_message(0, 0, 0, 0, 0, 0, 0, 0, 0)], 1.0)
@example([mavlink.MAVLink_attitude_message(0, 0.0, 0.0, math.nan, 0.0, 0.0, 0.0)], 1.0)
@example([mavlink.MAVLink_vfr_hud_message(0.0, 0.0, 400, 0, 0.0, 0.0)], 1.0)
@example([mavlink.MAVLink_vfr_hud_message(0.0, 0.0, -1, 0, 0.0, 0.0)], 1.0)
@example([mavlink.MAVLink_distance_sensor_message(0, 20, 700, 65535, 0, 0, 0, 0)], 1.0)
@example([mavlink.MAVLink_distance_sensor_message(0, 700, 20, 300, 0, 0, 0, 0)], 1.0)
@example([mavlink.MAVLink_gps_raw_int_message(0, 3, 1, 1, 0, 0, 0, 0, 0, 0, 0, 2**32 - 1, 0, 0, 0, 0)], 1.0)
def test_hostile_field_values_never_make_an_out_of_range_reading(messages: list[Any], now_s: float) -> None:
    decoder = MavlinkDecoder()
    state = VehicleState(heartbeat_timeout_s=1.5, stale_after_s=1.0, missing_rangefinders_clear=True)
    stream = BASELINE + b"".join(frame(message) for message in messages)
    for message in decoder.feed(stream):
        state.update(message, now_s)
        assert_in_range(state.gps(), state.heading(now_s), state.sonar(now_s))
    assert state.target == (1, 1)
    for channel in range(0, 20):
        value = state.rc_input_us(channel)
        assert value is None or 0 < value < 65535


def readings_after(*messages: Any) -> VehicleState:
    """The state after the baseline and these messages, all at clock time 1 s."""
    state = VehicleState(heartbeat_timeout_s=1.5, stale_after_s=1.0, missing_rangefinders_clear=False)
    for message in MavlinkDecoder().feed(BASELINE + b"".join(frame(m) for m in messages)):
        state.update(message, 1.0)
    return state


def test_the_baseline_reads_as_a_fix_a_heading_and_three_ranges() -> None:
    state = readings_after()
    assert state.gps() == GpsFix(33.034, -117.2815, 1.5, 1.0, fresh=True)
    assert state.heading(1.0) == CompassReading(90.0, "true", 1.0)
    assert state.sonar(1.0) == SonarRanges(1.5, 1.5, 1.5, 1.0)


@pytest.mark.parametrize(
    ("message", "absent"),
    [
        (mavlink.MAVLink_global_position_int_message(0, 2_000_000_000, 0, 0, 0, 0, 0, 0, 9000), "gps"),
        (mavlink.MAVLink_global_position_int_message(0, 0, 0, 0, 0, 0, 0, 0, 9000), "gps"),
        (
            mavlink.MAVLink_global_position_int_message(0, 330_340_000, 1_900_000_000, 0, 0, 0, 0, 0, 9000),
            "gps",
        ),
        (
            mavlink.MAVLink_global_position_int_message(0, 330_340_000, -1_172_815_000, 0, 0, 0, 0, 0, 65535),
            "heading",
        ),
        (
            mavlink.MAVLink_global_position_int_message(0, 330_340_000, -1_172_815_000, 0, 0, 0, 0, 0, 36000),
            "heading",
        ),
    ],
)
def test_out_of_range_fields_count_as_absent(message: Any, absent: str) -> None:
    state = readings_after(message)
    assert (state.gps() if absent == "gps" else state.heading(1.0)) is None


@pytest.mark.parametrize(
    ("message", "heading_deg"),
    [
        (mavlink.MAVLink_vfr_hud_message(0.0, 0.0, 400, 0, 0.0, 0.0), None),
        (mavlink.MAVLink_vfr_hud_message(0.0, 0.0, -1, 0, 0.0, 0.0), None),
        (mavlink.MAVLink_vfr_hud_message(0.0, 0.0, 360, 0, 0.0, 0.0), 0.0),
        (mavlink.MAVLink_attitude_message(0, 0.0, 0.0, math.nan, 0.0, 0.0, 0.0), None),
        (mavlink.MAVLink_attitude_message(0, 0.0, 0.0, 100.0, 0.0, 0.0, 0.0), None),
        (mavlink.MAVLink_attitude_message(0, 0.0, 0.0, -math.pi / 2, 0.0, 0.0, 0.0), 270.0),
    ],
)
def test_a_heading_fallback_is_range_checked(message: Any, heading_deg: float | None) -> None:
    no_hdg = mavlink.MAVLink_global_position_int_message(0, 330_340_000, -1_172_815_000, 0, 0, 0, 0, 0, 65535)
    reading = readings_after(no_hdg, message).heading(1.0)
    assert (reading.heading_deg if reading is not None else None) == (
        pytest.approx(heading_deg, abs=1e-5) if heading_deg is not None else None
    )


@pytest.mark.parametrize(
    ("current_cm", "low_cm", "high_cm", "range_m"),
    [(150, 20, 700, 1.5), (700, 20, 700, math.inf), (65535, 20, 700, math.inf), (20, 20, 700, 0.2),
     (5, 20, 700, 0.2), (0, 0, 700, 0.01)],
)  # fmt: skip
def test_a_range_beyond_its_sensor_is_no_echo_and_one_below_it_is_close(
    current_cm: int, low_cm: int, high_cm: int, range_m: float
) -> None:
    forward = mavlink.MAVLink_distance_sensor_message(0, low_cm, high_cm, current_cm, 1, 1, 0, 0)
    sonar = readings_after(forward).sonar(1.0)
    assert sonar is not None and sonar.centre_m == range_m


def test_a_sensor_without_a_valid_span_gives_no_reading() -> None:
    inverted = mavlink.MAVLink_distance_sensor_message(0, 700, 20, 300, 1, 1, 0, 0)
    assert readings_after(inverted).sonar(1.0) is None


@pytest.mark.parametrize(
    ("h_acc_mm", "eph", "fix_type", "accuracy_m", "fresh"),
    [(1500, 120, 3, 1.5, True), (0, 120, 3, 6.0, True), (0, 65535, 6, 0.04, True),
     (2**32 - 1, 80, 4, 1.6, True), (1500, 120, 2, 1.5, False), (1500, 120, 0, 1.5, False)],
)  # fmt: skip
def test_gps_accuracy_and_freshness(
    h_acc_mm: int, eph: int, fix_type: int, accuracy_m: float, fresh: bool
) -> None:
    raw = mavlink.MAVLink_gps_raw_int_message(0, fix_type, 1, 1, 0, eph, 0, 0, 0, 12, 0, h_acc_mm, 0, 0, 0, 0)
    fix = readings_after(raw).gps()
    assert fix is not None and fix.accuracy_m == pytest.approx(accuracy_m) and fix.fresh is fresh


@pytest.fixture(scope="module")
def live() -> Iterator[tuple[FakeArduPilotRover, MavlinkVehicle]]:
    body = KinematicBody()
    body.ranges_m = (1.0, 2.0, 3.0)
    fake = FakeArduPilotRover(RoverAutopilot(body, heartbeat_hz=5.0))
    fake.start()
    vehicle = MavlinkVehicle(MavlinkConfig(url=fake.url, heartbeat_timeout_s=1.0, command_timeout_s=0.3))
    vehicle.open()
    yield fake, vehicle
    vehicle.close()
    fake.stop()


@settings(max_examples=examples(25))
@given(live_pieces)
def test_a_live_driver_fed_garbage_keeps_its_readings_in_range_and_drives(
    live: tuple[FakeArduPilotRover, MavlinkVehicle], pieces: list[bytes]
) -> None:
    fake, vehicle = live
    for piece in pieces:
        fake.inject(piece)
    marker = f"after garbage {next(MARKERS)}"

    def through() -> bool:  # a clean STATUSTEXT after the garbage got through: the garbage was read
        fake.send(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_DEBUG, marker.encode()))
        return marker in vehicle.status_texts()

    assert wait_for(through, interval_s=0.02)
    assert_in_range(vehicle.latest_gps(), vehicle.latest_heading(), vehicle.latest_sonar())
    seen = len(fake.received("RC_CHANNELS_OVERRIDE"))
    assert wait_for(lambda: vehicle.latest_gps() is not None and vehicle.latest_sonar() is not None)
    assert_in_range(vehicle.latest_gps(), vehicle.latest_heading(), vehicle.latest_sonar())
    vehicle.set_pulses(1500, 1500)
    assert wait_for(lambda: len(fake.received("RC_CHANNELS_OVERRIDE")) > seen)

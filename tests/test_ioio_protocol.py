"""IOIO wire protocol: encoders byte for byte against the firmware layouts, and board-side framing."""

from __future__ import annotations

import pytest

from bt_nav.drivers import ioio_protocol as proto
from bt_nav.errors import DriverError

TIMING_50HZ = proto.PwmTiming.for_frequency(50)


def greeting(hw: bytes = b"SPRK0020", bl: bytes = b"IOIO0400", fw: bytes = b"IOIO0506") -> bytes:
    return b"\x00IOIO" + hw + bl + fw


@pytest.mark.parametrize(
    ("encoded", "expected"),
    [
        (proto.encode_check_interface(), b"\x02IOIO0005"),
        (proto.encode_soft_reset(), b"\x01"),
        (proto.encode_sync(), b"\x23"),
        (proto.encode_soft_close(), b"\x1d"),
        # pin 40 << 2 | value 1 << 1 | open-drain 0
        (proto.encode_set_pin_digital_out(40, True), bytes([0x03, 40 << 2 | 0x02])),
        (proto.encode_set_pin_digital_out(3, False, open_drain=True), bytes([0x03, 3 << 2 | 1])),
        (proto.encode_set_pin_pwm(3, 1), bytes([0x08, 3, 0x81])),
        # 50 Hz: 8x prescaler (code 3 -> scale_l bit0 and scale_h bit7), 40000 clocks of 0.5 us
        (
            proto.encode_set_pwm_period(2, TIMING_50HZ),
            bytes([0x0A, 0x80 | 2 << 1 | 1]) + (39999).to_bytes(2, "little"),
        ),
        (proto.encode_pwm_off(1), bytes([0x0A, 1 << 1, 0, 0])),
        # 1500 us = 3000 clocks; the register holds 2999, fraction 0
        (proto.encode_pulse_us(1, 1500, TIMING_50HZ), bytes([0x09, 1 << 2]) + (2999).to_bytes(2, "little")),
        (proto.encode_set_pin_analog_in(42), bytes([0x0B, 42])),
        (proto.encode_set_analog_in_sampling(43, True), bytes([0x0C, 0x80 | 43])),
        (proto.encode_set_analog_in_sampling(43, False), bytes([0x0C, 43])),
    ],
)
def test_encoders_match_firmware_layout(encoded: bytes, expected: bytes) -> None:
    assert encoded == expected


def test_pwm_timing_at_50hz_is_8x_prescaler_with_half_microsecond_clock() -> None:
    assert TIMING_50HZ.scale is proto.PwmScale.X8
    assert TIMING_50HZ.period_clocks == 40_000
    assert TIMING_50HZ.clock_us == pytest.approx(0.5)


@pytest.mark.parametrize("pulse_us", [1000, 1400, 1425, 1500, 1575, 1600, 1700, 2000, 1234.75])
def test_pulse_round_trips_through_duty_registers(pulse_us: float) -> None:
    duty, fraction = TIMING_50HZ.duty_for_pulse(pulse_us)
    assert TIMING_50HZ.pulse_for_duty(duty, fraction) == pytest.approx(pulse_us, abs=0.125)


def test_bad_arguments_raise_driver_error() -> None:
    with pytest.raises(DriverError, match="pin"):
        proto.encode_set_pin_digital_out(49, True)
    with pytest.raises(DriverError, match="PWM module"):
        proto.encode_set_pin_pwm(3, 9)
    with pytest.raises(DriverError, match="8-byte"):
        proto.encode_check_interface(b"IOIO5")
    with pytest.raises(DriverError, match="frequency"):
        proto.PwmTiming.for_frequency(0)


def test_parses_greeting_and_answers_split_at_every_byte() -> None:
    stream = greeting() + b"\x02\x01" + b"\x01" + b"\x23" + b"\x1d"
    parser = proto.BoardMessageParser()
    messages: list[proto.Message] = []
    for byte in stream:
        messages += parser.feed(bytes([byte]))
    assert messages == [
        proto.EstablishConnection("SPRK0020", "IOIO0400", "IOIO0506"),
        proto.CheckInterfaceResponse(supported=True),
        proto.SoftResetEcho(),
        proto.SyncEcho(),
        proto.SoftClose(),
    ]
    assert parser.buffered == 0


def test_check_interface_response_reads_bit0_only() -> None:
    assert proto.BoardMessageParser().feed(b"\x02\xfe") == [proto.CheckInterfaceResponse(False)]


def test_analog_format_then_packed_10_bit_status() -> None:
    values = (1023, 0, 513, 2, 700)  # five pins: two header bytes
    frame = bytes([0x0C, 5, 42, 43, 44, 45, 46]) + b"\x0b" + proto.pack_analog_values(values)
    parser = proto.BoardMessageParser()
    messages = parser.feed(frame)
    assert messages == [
        proto.AnalogInFormat((42, 43, 44, 45, 46)),
        proto.AnalogInStatus((42, 43, 44, 45, 46), values),
    ]
    assert len(proto.pack_analog_values(values)) == proto.analog_status_length(5) == 7


def test_packed_layout_puts_lsbs_in_group_header() -> None:
    # value 0b1011010111 (727): LSBs 0b11 in the header's bits 0-1, MSBs 0b10110101 after it
    assert proto.pack_analog_values([727]) == bytes([0b11, 0b10110101])
    assert proto.unpack_analog_values(bytes([0b11, 0b10110101]), 1) == (727,)


def test_soft_reset_echo_clears_the_analog_format() -> None:
    parser = proto.BoardMessageParser()
    parser.feed(bytes([0x0C, 1, 42]))
    parser.feed(b"\x01")
    assert parser.analog_pins == ()
    assert parser.feed(b"\x0b") == [proto.AnalogInStatus((), ())]


@pytest.mark.parametrize(
    ("frame", "expected"),
    [
        (bytes([0x04, 7 << 2 | 1]), proto.DigitalInStatus(7, True)),
        (bytes([0x06, 7 << 2]), proto.ChangeNotify(7, False)),
        (bytes([0x0E, 2 | 1 << 6]) + b"abc", proto.OtherBoardMessage(0x0E, bytes([0x42]) + b"abc")),
        (bytes([0x11, 0, 5]) + b"x", proto.OtherBoardMessage(0x11, b"\x00\x05x")),
        (bytes([0x14, 1, 2]) + b"hi", proto.OtherBoardMessage(0x14, b"\x01\x02hi")),
        (bytes([0x14, 1, 0xFF]), proto.OtherBoardMessage(0x14, b"\x01\xff")),
        (bytes([0x1C, 0x01]) + b"1234", proto.OtherBoardMessage(0x1C, b"\x011234")),
        (bytes([0x1C, 0x41, 9]), proto.OtherBoardMessage(0x1C, b"\x41\x09")),
        (bytes([0x20, 2, 9]), proto.OtherBoardMessage(0x20, b"\x02\x09")),
        (bytes([0x20, 3]), proto.OtherBoardMessage(0x20, b"\x03")),
        (bytes([0x1E, 1, 2]), proto.OtherBoardMessage(0x1E, b"\x01\x02")),
    ],
)
def test_frames_past_messages_bt_nav_does_not_use(frame: bytes, expected: proto.Message) -> None:
    parser = proto.BoardMessageParser()
    assert parser.feed(frame + b"\x23") == [expected, proto.SyncEcho()]


def test_unknown_opcode_names_byte_and_offset_then_resyncs_at_next_greeting() -> None:
    parser = proto.BoardMessageParser(port="/dev/ttyACM0")
    with pytest.raises(DriverError, match=r"/dev/ttyACM0: unknown .* 0x99 at stream offset 1"):
        parser.feed(b"\x23\x99\x23\x23" + greeting())
    assert parser.feed(b"") == [proto.EstablishConnection("SPRK0020", "IOIO0400", "IOIO0506")]
    assert parser.feed(b"\x23") == [proto.SyncEcho()]


def test_bad_greeting_magic_is_an_error() -> None:
    with pytest.raises(DriverError, match="magic byte 0x58 at stream offset 2"):
        proto.BoardMessageParser().feed(b"\x00IXIO")


def test_unknown_sequencer_event_is_an_error() -> None:
    with pytest.raises(DriverError, match="sequencer event 0x06"):
        proto.BoardMessageParser().feed(b"\x20\x06")


def test_host_command_parser_frames_fixed_commands_and_rejects_others() -> None:
    parser = proto.HostCommandParser()
    stream = proto.encode_check_interface() + proto.encode_pulse_us(0, 1600, TIMING_50HZ)
    commands = parser.feed(stream[:5]) + parser.feed(stream[5:])
    assert [c.opcode for c in commands] == [0x02, 0x09]
    assert commands[0].args == b"IOIO0005"
    with pytest.raises(DriverError, match="0x24"):
        parser.feed(b"\x24")

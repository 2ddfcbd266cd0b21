"""The IOIO wire protocol (app layer v1, interface `IOIO0005`): opcodes, encoders and framing.

Byte layouts follow the IOIO firmware (`ytai/ioio`, `firmware/app_layer_v1/protocol_defs.h` and
`protocol.c`) and its host library (`IOIOProtocol.java`). The firmware's bit fields are packed
least-significant bit first, multi-byte integers are little-endian. Nothing here does I/O: encoders
return bytes, and `BoardMessageParser` turns bytes from the board into typed messages, so framing
can be unit-tested and fuzzed. `HostCommandParser` frames the other direction, for fake boards.

Several opcodes mean one thing host -> board and another board -> host (0x0B is SET_PIN_ANALOG_IN
one way and REPORT_ANALOG_IN_STATUS the other), hence two tables.
"""

from __future__ import annotations

import enum
import struct
from collections.abc import Callable
from dataclasses import dataclass

from bt_nav.errors import DriverError

INTERFACE_ID = b"IOIO0005"
"""The protocol interface the host asks for in CHECK_INTERFACE."""
MAGIC = b"IOIO"
"""The magic that opens ESTABLISH_CONNECTION (and HARD_RESET)."""
ID_LENGTH = 8
"""Length of each ASCII id (hardware, bootloader, firmware) in ESTABLISH_CONNECTION."""
ADC_MAX = 1023
"""Full scale of the 10-bit ADC."""
SYSTEM_CLOCK_HZ = 16_000_000
"""The PIC24's peripheral clock that feeds the PWM (output-compare) modules."""
NUM_PINS = 49
"""Pins 0..48 of the IOIO-OTG."""
NUM_PWM_MODULES = 9
"""Output-compare modules available for PWM."""


class HostOp(enum.IntEnum):
    """Opcodes of messages the host sends to the board."""

    HARD_RESET = 0x00
    SOFT_RESET = 0x01
    CHECK_INTERFACE = 0x02
    SET_PIN_DIGITAL_OUT = 0x03
    SET_DIGITAL_OUT_LEVEL = 0x04
    SET_PIN_DIGITAL_IN = 0x05
    SET_CHANGE_NOTIFY = 0x06
    REGISTER_PERIODIC_DIGITAL_SAMPLING = 0x07
    SET_PIN_PWM = 0x08
    SET_PWM_DUTY_CYCLE = 0x09
    SET_PWM_PERIOD = 0x0A
    SET_PIN_ANALOG_IN = 0x0B
    SET_ANALOG_IN_SAMPLING = 0x0C
    SOFT_CLOSE = 0x1D
    SYNC = 0x23


class BoardOp(enum.IntEnum):
    """Opcodes of messages the board sends to the host."""

    ESTABLISH_CONNECTION = 0x00
    SOFT_RESET = 0x01
    CHECK_INTERFACE_RESPONSE = 0x02
    REPORT_DIGITAL_IN_STATUS = 0x04
    SET_CHANGE_NOTIFY = 0x06
    REPORT_ANALOG_IN_STATUS = 0x0B
    REPORT_ANALOG_IN_FORMAT = 0x0C
    UART_STATUS = 0x0D
    UART_DATA = 0x0E
    UART_REPORT_TX_STATUS = 0x0F
    SPI_STATUS = 0x10
    SPI_DATA = 0x11
    SPI_REPORT_TX_STATUS = 0x12
    I2C_STATUS = 0x13
    I2C_RESULT = 0x14
    I2C_REPORT_TX_STATUS = 0x15
    ICSP_REPORT_RX_STATUS = 0x16
    ICSP_RESULT = 0x17
    ICSP_CONFIG = 0x1A
    INCAP_STATUS = 0x1B
    INCAP_REPORT = 0x1C
    SOFT_CLOSE = 0x1D
    CAPSENSE_REPORT = 0x1E
    SET_CAPSENSE_SAMPLING = 0x1F
    SEQUENCER_EVENT = 0x20
    SYNC = 0x23


class PwmScale(enum.Enum):
    """PWM clock prescalers: (divider, 2-bit encoding), as in the firmware's CLK_SRC table."""

    X1 = (1, 0)
    X8 = (8, 3)
    X64 = (64, 2)
    X256 = (256, 1)

    @property
    def divider(self) -> int:
        """How many system clocks make one PWM clock."""
        return self.value[0]

    @property
    def encoding(self) -> int:
        """The 2-bit code sent in SET_PWM_PERIOD."""
        return self.value[1]

    @classmethod
    def from_encoding(cls, encoding: int) -> PwmScale:
        """The scale sent as `encoding` (0..3)."""
        return next(scale for scale in cls if scale.encoding == encoding)


@dataclass(frozen=True, slots=True)
class PwmTiming:
    """The period register setting for one PWM frequency, as the host library derives it.

    Args:
        scale: Clock prescaler.
        period_clocks: Period length in PWM clocks (the register holds one less).
    """

    scale: PwmScale
    period_clocks: int

    @property
    def clock_us(self) -> float:
        """Length of one PWM clock in microseconds."""
        return 1e6 * self.scale.divider / SYSTEM_CLOCK_HZ

    @classmethod
    def for_frequency(cls, frequency_hz: int) -> PwmTiming:
        """Pick the finest prescaler whose period fits the 16-bit register.

        Args:
            frequency_hz: PWM frequency in hertz (50 for RC servos).

        Raises:
            DriverError: If no prescaler reaches that frequency.
        """
        for scale in PwmScale:
            period = SYSTEM_CLOCK_HZ // scale.divider // max(1, frequency_hz)
            if frequency_hz > 0 and period <= 0x10000:
                return cls(scale, period)
        raise DriverError(f"Expected a PWM frequency of 1 Hz or more, actually: {frequency_hz} Hz")

    def duty_for_pulse(self, pulse_us: float) -> tuple[int, int]:
        """Encode a pulse width as (duty register, 2-bit fraction), like `PwmImpl.setPulseWidth`.

        Args:
            pulse_us: High time per period in microseconds.
        """
        clocks = min(max(pulse_us, 0.0) / self.clock_us, float(self.period_clocks)) - 1.0
        if clocks < 1.0:
            return 0, 0
        return int(clocks), int(clocks * 4) & 0x03

    def pulse_for_duty(self, duty: int, fraction: int) -> float:
        """Decode (duty register, fraction) back to a pulse width in microseconds (0 when off)."""
        if duty == 0 and fraction == 0:
            return 0.0
        return (duty + 1 + fraction / 4.0) * self.clock_us


# --- host -> board encoders ------------------------------------------------------------------


def encode_check_interface(interface_id: bytes = INTERFACE_ID) -> bytes:
    """CHECK_INTERFACE: ask whether the firmware speaks `interface_id` (8 ASCII bytes)."""
    if len(interface_id) != ID_LENGTH:
        raise DriverError(f"Expected an 8-byte interface id, actually: {interface_id!r}")
    return bytes([HostOp.CHECK_INTERFACE]) + interface_id


def encode_soft_reset() -> bytes:
    """SOFT_RESET: return every pin and module to its power-on state (the board echoes it)."""
    return bytes([HostOp.SOFT_RESET])


def encode_sync() -> bytes:
    """SYNC: a no-op the board echoes once it has handled everything sent before it."""
    return bytes([HostOp.SYNC])


def encode_soft_close() -> bytes:
    """SOFT_CLOSE: ask the board to close the connection (it echoes, then closes)."""
    return bytes([HostOp.SOFT_CLOSE])


def _check_pin(pin: int) -> int:
    if not 0 <= pin < NUM_PINS:
        raise DriverError(f"Expected an IOIO pin in [0, {NUM_PINS - 1}], actually: {pin}")
    return pin


def _check_pwm(pwm_num: int) -> int:
    if not 0 <= pwm_num < NUM_PWM_MODULES:
        raise DriverError(f"Expected a PWM module in [0, {NUM_PWM_MODULES - 1}], actually: {pwm_num}")
    return pwm_num


def encode_set_pin_digital_out(pin: int, value: bool, open_drain: bool = False) -> bytes:
    """SET_PIN_DIGITAL_OUT: make `pin` an output at level `value`."""
    arg = _check_pin(pin) << 2 | int(value) << 1 | int(open_drain)
    return bytes([HostOp.SET_PIN_DIGITAL_OUT, arg])


def encode_set_pin_pwm(pin: int, pwm_num: int, enable: bool = True) -> bytes:
    """SET_PIN_PWM: route PWM module `pwm_num` to `pin` (or unroute it)."""
    return bytes([HostOp.SET_PIN_PWM, _check_pin(pin), int(enable) << 7 | _check_pwm(pwm_num)])


def encode_set_pwm_period(pwm_num: int, timing: PwmTiming) -> bytes:
    """SET_PWM_PERIOD: start module `pwm_num` with the period of `timing` (sent as clocks - 1)."""
    code = timing.scale.encoding
    arg = (code & 0x02) << 6 | _check_pwm(pwm_num) << 1 | (code & 0x01)
    return bytes([HostOp.SET_PWM_PERIOD, arg]) + struct.pack("<H", timing.period_clocks - 1)


def encode_pwm_off(pwm_num: int) -> bytes:
    """SET_PWM_PERIOD with period 0: stop module `pwm_num` (no pulses at all)."""
    return bytes([HostOp.SET_PWM_PERIOD, _check_pwm(pwm_num) << 1, 0, 0])


def encode_set_pwm_duty_cycle(pwm_num: int, duty: int, fraction: int) -> bytes:
    """SET_PWM_DUTY_CYCLE: set the high time of module `pwm_num` in PWM clocks (+ quarters)."""
    arg = _check_pwm(pwm_num) << 2 | (fraction & 0x03)
    return bytes([HostOp.SET_PWM_DUTY_CYCLE, arg]) + struct.pack("<H", duty & 0xFFFF)


def encode_pulse_us(pwm_num: int, pulse_us: float, timing: PwmTiming) -> bytes:
    """SET_PWM_DUTY_CYCLE for a pulse width in microseconds (RC servo style)."""
    duty, fraction = timing.duty_for_pulse(pulse_us)
    return encode_set_pwm_duty_cycle(pwm_num, duty, fraction)


def encode_set_pin_analog_in(pin: int) -> bytes:
    """SET_PIN_ANALOG_IN: make `pin` an analog input."""
    return bytes([HostOp.SET_PIN_ANALOG_IN, _check_pin(pin)])


def encode_set_analog_in_sampling(pin: int, enable: bool) -> bytes:
    """SET_ANALOG_IN_SAMPLING: add `pin` to (or remove it from) the board's 1 kHz analog scan."""
    return bytes([HostOp.SET_ANALOG_IN_SAMPLING, int(enable) << 7 | _check_pin(pin)])


# --- board -> host messages ------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class EstablishConnection:
    """The board's greeting at the start of every connection (a new session).

    Args:
        hardware_id: Hardware version, e.g. 'SPRK0020' for the IOIO-OTG.
        bootloader_id: Bootloader version, e.g. 'IOIO0400'.
        firmware_id: Application firmware version, e.g. 'IOIO0506'.
    """

    hardware_id: str
    bootloader_id: str
    firmware_id: str


@dataclass(frozen=True, slots=True)
class CheckInterfaceResponse:
    """Answer to CHECK_INTERFACE.

    Args:
        supported: True when the firmware speaks the requested interface.
    """

    supported: bool


@dataclass(frozen=True, slots=True)
class SoftResetEcho:
    """Echo of SOFT_RESET: every pin and module is back at its power-on state."""


@dataclass(frozen=True, slots=True)
class SyncEcho:
    """Echo of SYNC: the board has handled everything the host sent before it."""


@dataclass(frozen=True, slots=True)
class SoftClose:
    """The board is closing the connection."""


@dataclass(frozen=True, slots=True)
class AnalogInFormat:
    """Which pins the following analog reports carry, in order.

    Args:
        pins: Pin numbers in report order (the board's analog channel order).
    """

    pins: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class AnalogInStatus:
    """One analog scan: a 10-bit reading per pin of the current format.

    Args:
        pins: Pin numbers, as the last AnalogInFormat listed them.
        values: ADC counts in [0, 1023], one per pin.
    """

    pins: tuple[int, ...]
    values: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class DigitalInStatus:
    """A digital input's level (after a change notification).

    Args:
        pin: Pin number.
        level: True for high.
    """

    pin: int
    level: bool


@dataclass(frozen=True, slots=True)
class ChangeNotify:
    """Echo of SET_CHANGE_NOTIFY.

    Args:
        pin: Pin number.
        enabled: Whether changes on the pin are now reported.
    """

    pin: int
    enabled: bool


@dataclass(frozen=True, slots=True)
class OtherBoardMessage:
    """A board message bt_nav does not use (UART, SPI, I2C, ICSP, input capture, ...), framed past.

    Args:
        opcode: The message type byte.
        payload: The bytes after the opcode.
    """

    opcode: int
    payload: bytes


Message = (
    EstablishConnection
    | CheckInterfaceResponse
    | SoftResetEcho
    | SyncEcho
    | SoftClose
    | AnalogInFormat
    | AnalogInStatus
    | DigitalInStatus
    | ChangeNotify
    | OtherBoardMessage
)

_FIXED_LENGTH: dict[int, int] = {
    BoardOp.ESTABLISH_CONNECTION: len(MAGIC) + 3 * ID_LENGTH,
    BoardOp.SOFT_RESET: 0,
    BoardOp.CHECK_INTERFACE_RESPONSE: 1,
    BoardOp.REPORT_DIGITAL_IN_STATUS: 1,
    BoardOp.SET_CHANGE_NOTIFY: 1,
    BoardOp.UART_STATUS: 1,
    BoardOp.UART_REPORT_TX_STATUS: 2,
    BoardOp.SPI_STATUS: 1,
    BoardOp.SPI_REPORT_TX_STATUS: 2,
    BoardOp.I2C_STATUS: 1,
    BoardOp.I2C_REPORT_TX_STATUS: 2,
    BoardOp.ICSP_REPORT_RX_STATUS: 2,
    BoardOp.ICSP_RESULT: 2,
    BoardOp.ICSP_CONFIG: 1,
    BoardOp.INCAP_STATUS: 1,
    BoardOp.SOFT_CLOSE: 0,
    BoardOp.CAPSENSE_REPORT: 2,
    BoardOp.SET_CAPSENSE_SAMPLING: 1,
    BoardOp.SYNC: 0,
}
_SEQUENCER_EVENTS = 6  # PAUSED, STALLED, OPENED, NEXT_CUE, STOPPED, CLOSED
_SEQUENCER_EVENTS_WITH_ARG = (2, 4)  # OPENED and STOPPED carry one more byte

MAX_BOARD_MESSAGE_BYTES = 1 + 2 + 255
"""The longest board message (I2C_RESULT with 255 data bytes)."""


def analog_status_length(num_pins: int) -> int:
    """Payload bytes of REPORT_ANALOG_IN_STATUS for `num_pins`: a header byte per group of four."""
    return num_pins + (num_pins + 3) // 4


def pack_analog_values(values: tuple[int, ...] | list[int]) -> bytes:
    """Pack 10-bit readings like the firmware: per group of four, a byte of 2-bit LSBs, then MSBs.

    Args:
        values: ADC counts in [0, 1023].
    """
    out = bytearray()
    for start in range(0, len(values), 4):
        group = [max(0, min(ADC_MAX, int(v))) for v in values[start : start + 4]]
        out.append(sum((v & 0x03) << (2 * i) for i, v in enumerate(group)))
        out.extend(v >> 2 for v in group)
    return bytes(out)


def unpack_analog_values(payload: bytes, num_pins: int) -> tuple[int, ...]:
    """Inverse of `pack_analog_values` for `num_pins` readings."""
    values: list[int] = []
    pos = 0
    header = 0
    for i in range(num_pins):
        if i % 4 == 0:
            header = payload[pos]
            pos += 1
        values.append(payload[pos] << 2 | (header & 0x03))
        header >>= 2
        pos += 1
    return tuple(values)


class BoardMessageParser:
    """Incremental, I/O-free framing of the byte stream a board sends.

    Feed it whatever arrived; it returns every complete message and keeps the partial tail (never
    more than `MAX_BOARD_MESSAGE_BYTES`). It tracks the analog report format, since the length of
    REPORT_ANALOG_IN_STATUS depends on it. An opcode the firmware never sends, or a bad
    ESTABLISH_CONNECTION magic, means the stream is out of step: `feed` raises `DriverError` naming
    the byte and its offset in the stream (messages completed earlier in that call are dropped with
    it). The parser then skips input until the next ESTABLISH_CONNECTION, which the board sends when
    it reconnects after closing the channel; the unread rest of the failed call is kept, so call
    `feed(b"")` until it stops raising to go on.

    Args:
        port: Name of the link, for error messages.
    """

    def __init__(self, port: str = "ioio") -> None:
        self._port = port
        self._buffer = bytearray()
        self._offset = 0  # stream offset of self._buffer[0]
        self._format: tuple[int, ...] = ()
        self._hunting = False
        self._pending = b""

    @property
    def buffered(self) -> int:
        """Bytes held while waiting for the rest of a message."""
        return len(self._buffer)

    @property
    def in_sync(self) -> bool:
        """False after an error, until the next ESTABLISH_CONNECTION."""
        return not self._hunting

    @property
    def analog_pins(self) -> tuple[int, ...]:
        """The pins of the current analog report format."""
        return self._format

    def feed(self, data: bytes) -> list[Message]:
        """Take bytes from the board; return the messages they complete.

        Args:
            data: Bytes in the order they arrived.

        Raises:
            DriverError: On a byte that cannot start or continue a valid message.
        """
        data, self._pending = self._pending + data, b""
        messages: list[Message] = []
        start = 0
        while True:  # in slices, so the buffer never holds more than two messages' worth
            end = start + MAX_BOARD_MESSAGE_BYTES
            self._buffer += data[start:end]
            try:
                self._drain(messages)
            except DriverError:
                self._pending = data[end:]
                raise
            if end >= len(data):
                return messages
            start = end

    def _drain(self, messages: list[Message]) -> None:
        while self._buffer:
            if self._hunting and not self._skip_to_magic():
                return
            length = self._frame_length()
            if length is None or len(self._buffer) < length:
                return
            frame = bytes(self._buffer[:length])
            del self._buffer[:length]
            self._offset += length
            messages.append(self._decode(frame))

    def _skip_to_magic(self) -> bool:
        marker = bytes([BoardOp.ESTABLISH_CONNECTION]) + MAGIC
        index = self._buffer.find(marker)
        if index < 0:
            keep = len(marker) - 1
            drop = max(0, len(self._buffer) - keep)
            del self._buffer[:drop]
            self._offset += drop
            return False
        del self._buffer[:index]
        self._offset += index
        self._hunting = False
        return True

    def _fail(self, position: int, what: str) -> DriverError:
        value = self._buffer[position]
        offset = self._offset + position
        del self._buffer[:1]
        self._offset += 1
        self._hunting = True
        return DriverError(
            f"{self._port}: {what} 0x{value:02X} at stream offset {offset}; "
            "resynchronising at the next ESTABLISH_CONNECTION"
        )

    def _frame_length(self) -> int | None:
        """Total length of the frame at the buffer's head, or None until it can be known."""
        opcode = self._buffer[0]
        if opcode == BoardOp.ESTABLISH_CONNECTION:
            self._check_magic()
        if opcode in _FIXED_LENGTH:
            return 1 + _FIXED_LENGTH[opcode]
        if opcode == BoardOp.REPORT_ANALOG_IN_STATUS:
            return 1 + analog_status_length(len(self._format))
        variable = _VARIABLE_LENGTH.get(opcode)
        if variable is None:
            raise self._fail(0, "unknown board message type")
        return variable(self)

    def _check_magic(self) -> None:
        for i, expected in enumerate(MAGIC, start=1):
            if i < len(self._buffer) and self._buffer[i] != expected:
                raise self._fail(i, "bad ESTABLISH_CONNECTION magic byte")

    def _byte_at(self, position: int) -> int | None:
        return self._buffer[position] if position < len(self._buffer) else None

    def _analog_format_length(self) -> int | None:
        count = self._byte_at(1)
        return None if count is None else 2 + count

    def _uart_data_length(self) -> int | None:
        arg = self._byte_at(1)
        return None if arg is None else 2 + (arg & 0x3F) + 1

    def _spi_data_length(self) -> int | None:
        arg = self._byte_at(1)
        return None if arg is None else 3 + (arg & 0x3F) + 1

    def _i2c_result_length(self) -> int | None:
        size = self._byte_at(2)
        if size is None:
            return None
        return 3 + (0 if size == 0xFF else size)

    def _incap_report_length(self) -> int | None:
        arg = self._byte_at(1)
        return None if arg is None else 2 + ((arg >> 6) or 4)

    def _sequencer_event_length(self) -> int | None:
        event = self._byte_at(1)
        if event is None:
            return None
        if event >= _SEQUENCER_EVENTS:
            raise self._fail(1, "unknown sequencer event")
        return 2 + (event in _SEQUENCER_EVENTS_WITH_ARG)

    def _decode(self, frame: bytes) -> Message:
        opcode, payload = frame[0], frame[1:]
        if opcode == BoardOp.ESTABLISH_CONNECTION:
            ids = [payload[4 + 8 * i : 12 + 8 * i].decode("latin-1") for i in range(3)]
            self._format = ()
            return EstablishConnection(*ids)
        if opcode == BoardOp.SOFT_RESET:
            self._format = ()
            return SoftResetEcho()
        if opcode == BoardOp.REPORT_ANALOG_IN_FORMAT:
            self._format = tuple(payload[1:])
            return AnalogInFormat(self._format)
        if opcode == BoardOp.REPORT_ANALOG_IN_STATUS:
            return AnalogInStatus(self._format, unpack_analog_values(payload, len(self._format)))
        return _decode_simple(opcode, payload)


def _decode_simple(opcode: int, payload: bytes) -> Message:
    if opcode == BoardOp.CHECK_INTERFACE_RESPONSE:
        return CheckInterfaceResponse(bool(payload[0] & 0x01))
    if opcode == BoardOp.SYNC:
        return SyncEcho()
    if opcode == BoardOp.SOFT_CLOSE:
        return SoftClose()
    if opcode == BoardOp.REPORT_DIGITAL_IN_STATUS:
        return DigitalInStatus(payload[0] >> 2, bool(payload[0] & 0x01))
    if opcode == BoardOp.SET_CHANGE_NOTIFY:
        return ChangeNotify(payload[0] >> 2, bool(payload[0] & 0x01))
    return OtherBoardMessage(opcode, payload)


_VARIABLE_LENGTH: dict[int, Callable[[BoardMessageParser], int | None]] = {
    BoardOp.REPORT_ANALOG_IN_FORMAT: BoardMessageParser._analog_format_length,
    BoardOp.UART_DATA: BoardMessageParser._uart_data_length,
    BoardOp.SPI_DATA: BoardMessageParser._spi_data_length,
    BoardOp.I2C_RESULT: BoardMessageParser._i2c_result_length,
    BoardOp.INCAP_REPORT: BoardMessageParser._incap_report_length,
    BoardOp.SEQUENCER_EVENT: BoardMessageParser._sequencer_event_length,
}


# --- board-side framing (for fake boards) ----------------------------------------------------


@dataclass(frozen=True, slots=True)
class HostCommand:
    """One host -> board message as a board frames it.

    Args:
        opcode: The message type byte.
        args: The fixed argument bytes after it.
    """

    opcode: int
    args: bytes


_HOST_ARG_LENGTH: dict[int, int] = {
    HostOp.HARD_RESET: 4,
    HostOp.SOFT_RESET: 0,
    HostOp.CHECK_INTERFACE: 8,
    HostOp.SET_PIN_DIGITAL_OUT: 1,
    HostOp.SET_DIGITAL_OUT_LEVEL: 1,
    HostOp.SET_PIN_DIGITAL_IN: 1,
    HostOp.SET_CHANGE_NOTIFY: 1,
    HostOp.REGISTER_PERIODIC_DIGITAL_SAMPLING: 2,
    HostOp.SET_PIN_PWM: 2,
    HostOp.SET_PWM_DUTY_CYCLE: 3,
    HostOp.SET_PWM_PERIOD: 3,
    HostOp.SET_PIN_ANALOG_IN: 1,
    HostOp.SET_ANALOG_IN_SAMPLING: 1,
    HostOp.SOFT_CLOSE: 0,
    HostOp.SYNC: 0,
}


class HostCommandParser:
    """Board-side framing of the fixed-size host commands bt_nav uses (the firmware's arg table).

    The firmware rejects a message type it does not know; this parser also rejects the variable-size
    commands (UART, SPI, I2C, sequencer) that a fake board does not emulate.

    Args:
        port: Name of the link, for error messages.
    """

    def __init__(self, port: str = "fake-ioio") -> None:
        self._port = port
        self._buffer = bytearray()
        self._offset = 0

    def feed(self, data: bytes) -> list[HostCommand]:
        """Take bytes from the host; return the commands they complete.

        Raises:
            DriverError: On an unknown or unsupported message type (the buffer is dropped).
        """
        self._buffer += data
        commands: list[HostCommand] = []
        while self._buffer:
            opcode = self._buffer[0]
            length = _HOST_ARG_LENGTH.get(opcode)
            if length is None:
                offset = self._offset
                self._offset += len(self._buffer)
                self._buffer.clear()
                raise DriverError(
                    f"{self._port}: unknown host message type 0x{opcode:02X} at offset {offset}"
                )
            if len(self._buffer) < 1 + length:
                break
            commands.append(HostCommand(opcode, bytes(self._buffer[1 : 1 + length])))
            del self._buffer[: 1 + length]
            self._offset += 1 + length
        return commands

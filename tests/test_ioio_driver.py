"""IoioBoard against the fake board over a real pty (or a real board: BT_NAV_TEST_PORT=/dev/ttyACM0).

Tests that need to see inside the board (decoded pulses, set sonar values, dropped links) are
skipped on real hardware; the rest run on both.
"""

from __future__ import annotations

import datetime as dt
import errno
import logging
import os
import threading
from collections.abc import Iterator

import pytest
import serial
from typer import Typer
from typer.testing import CliRunner

from bt_nav.blackboard.command import MotorCommand
from bt_nav.cli import doctor
from bt_nav.clock import WallClock
from bt_nav.drivers import ioio_protocol as proto
from bt_nav.drivers.ioio import IoioBoard, IoioConfig, LinkState
from bt_nav.drivers.phone import PhoneBridge, PhoneBridgeConfig
from bt_nav.drivers.robot import IoioSonars, RobotDriver, SensorRoles
from bt_nav.errors import DriverError, DriverTimeout, LinkDown
from bt_nav.testing.fake_ioio import FakeIoioBoard
from bt_nav.testing.fake_phone import FakeBridgePhone
from bt_nav.testing.polling import wait_for

REAL_PORT = os.environ.get("BT_NAV_TEST_PORT")
needs_fake = pytest.mark.skipif(REAL_PORT is not None, reason="needs the fake board's internals")
_clock = WallClock()


@pytest.fixture
def fake() -> Iterator[FakeIoioBoard | None]:
    if REAL_PORT is not None:
        yield None
        return
    board = FakeIoioBoard()
    board.start()
    yield board
    board.stop()


@pytest.fixture
def config(fake: FakeIoioBoard | None) -> IoioConfig:
    url = REAL_PORT if REAL_PORT is not None else fake.port if fake else ""
    return IoioConfig(url=url, handshake_timeout_s=2.0, reconnect_interval_s=0.2, ready_timeout_s=0.3)


@pytest.fixture
def board(config: IoioConfig) -> Iterator[IoioBoard]:
    client = IoioBoard(config)
    client.open()
    yield client
    client.close()


def test_handshake_reports_board_ids(board: IoioBoard, fake: FakeIoioBoard | None) -> None:
    assert board.state is LinkState.READY
    assert board.ids is not None
    if fake is not None:
        assert (board.ids.hardware, board.ids.firmware) == ("SPRK0020", "IOIO0506")
    assert board.sync() < 1.0


@needs_fake
def test_setup_configures_pins_as_the_lab_app(board: IoioBoard, fake: FakeIoioBoard) -> None:
    board.sync()
    assert [fake.pulse_us(pin) for pin in (3, 4, 5, 6)] == [1500.0] * 4
    assert fake.frequency_hz(3) == pytest.approx(50.0)
    assert fake.digital_out(40) is True  # sonar trigger held high
    assert fake.sampled_pins == (42, 43, 44)


@needs_fake
@pytest.mark.parametrize(
    ("commanded", "decoded"),
    [((1600, 1425), (1600, 1425)), ((1700, 1600), (1700, 1600)), ((900, 2300), (1000, 2000))],
)
def test_fake_decodes_the_commanded_pulse_widths(
    board: IoioBoard, fake: FakeIoioBoard, commanded: tuple[int, int], decoded: tuple[int, int]
) -> None:
    board.set_pulses(*commanded)
    board.sync()  # the board has handled the duty cycles once SYNC comes back
    assert (fake.pulse_us(3), fake.pulse_us(4)) == decoded
    assert board.commanded_us == decoded


@needs_fake
def test_sonar_inches_come_from_analog_reports(board: IoioBoard, fake: FakeIoioBoard) -> None:
    for pin, inches in ((42, 9.0), (43, 30.0), (44, 120.0)):
        fake.set_sonar_inches(pin, inches)

    def ranges() -> tuple[float, float, float] | None:
        reading = board.sonar_inches()
        return None if reading is None else (reading.left_in, reading.centre_in, reading.right_in)

    one_count_in = 512 / 1023
    assert wait_for(lambda: ranges() == pytest.approx((9.0, 30.0, 120.0), abs=one_count_in))


def test_sonar_reports_arrive(board: IoioBoard) -> None:
    assert wait_for(lambda: board.sonar_inches() is not None)


@needs_fake
def test_watchdog_goes_neutral_half_a_second_after_the_last_command(
    board: IoioBoard, fake: FakeIoioBoard, caplog: pytest.LogCaptureFixture
) -> None:
    board.set_pulses(1700, 1575)
    sent_s = _clock.now()
    board.sync()
    assert fake.pulse_us(3) == 1700
    assert wait_for(lambda: fake.pulse_us(3) == 1500 and fake.pulse_us(4) == 1500, timeout_s=1.5)
    elapsed_s = _clock.now() - sent_s
    assert 0.45 <= elapsed_s <= 0.5 + 0.25
    assert board.commanded_us == (1500, 1500)
    assert any("watchdog" in record.getMessage() for record in caplog.records)


def test_commands_keep_the_watchdog_quiet(board: IoioBoard) -> None:
    pause = threading.Event()
    for _ in range(8):
        board.set_pulses(1600, 1500)
        pause.wait(0.1)
    assert board.commanded_us == (1600, 1500)
    board.set_pulses(1500, 1500)


@needs_fake
def test_link_loss_goes_neutral_and_refuses_commands(
    board: IoioBoard, fake: FakeIoioBoard, caplog: pytest.LogCaptureFixture
) -> None:
    board.set_pulses(1700, 1500)
    board.sync()
    fake.drop_link()
    assert wait_for(lambda: board.state is LinkState.LOST)
    assert board.commanded_us == (1500, 1500)
    assert fake.pulse_us(3) is None  # the board stopped all pulses itself
    assert any("link lost" in record.getMessage() for record in caplog.records)
    with pytest.raises(LinkDown, match="not ready"):
        board.set_pulses(1600, 1500)


@needs_fake
@pytest.mark.filterwarnings("error::pytest.PytestUnhandledThreadExceptionWarning")
def test_an_os_error_from_the_port_ends_the_session_as_a_link_drop(
    config: IoioConfig, fake: FakeIoioBoard, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    """A pty whose board end closed fails `in_waiting` with a bare OSError, which pyserial's reader misses."""
    dead = threading.Event()
    open_port = serial.serial_for_url

    def port_that_dies(url: str, **kwargs: object) -> serial.SerialBase:
        port = open_port(url, **kwargs)
        base = type(port)

        class DeadPty(base):  # type: ignore[misc,valid-type]
            @property
            def in_waiting(self) -> int:
                if dead.is_set():
                    raise OSError(errno.EIO, "Input/output error")
                return int(base.in_waiting.fget(self))

        port.__class__ = DeadPty
        return port

    monkeypatch.setattr(serial, "serial_for_url", port_that_dies)
    board = IoioBoard(config)
    board.open()
    try:
        board.set_pulses(1700, 1500)
        board.sync()
        with caplog.at_level(logging.WARNING):
            dead.set()  # the reader's next look at the port fails (the fake reports its sonars every 10 ms)
            assert wait_for(lambda: board.state is LinkState.LOST)
        assert board.commanded_us == (1500, 1500)
        assert any("link lost: [Errno 5] Input/output error" in r.getMessage() for r in caplog.records)
        with pytest.raises(LinkDown, match="not ready"):
            board.set_pulses(1600, 1500)
    finally:
        board.close()
    assert board.state is LinkState.CLOSED


@needs_fake
def test_a_board_that_loses_power_is_set_up_again_on_its_return(tmp_path, caplog) -> None:  # type: ignore[no-untyped-def]
    fake = FakeIoioBoard(link_path=tmp_path / "rfcomm0")
    fake.start()
    board = IoioBoard(IoioConfig(url=fake.port, reconnect_interval_s=0.05))
    try:
        board.open()
        board.set_pulses(1700, 1600)
        board.sync()
        fake.power_off()
        assert wait_for(lambda: board.state is LinkState.LOST)
        with pytest.raises(LinkDown):
            board.set_pulses(1700, 1600)
        fake.power_on()
        assert wait_for(lambda: board.state is LinkState.READY)
        assert fake.sessions == 2 and fake.sampled_pins == (42, 43, 44)
        assert board.commanded_us == (1500, 1500) == (fake.pulse_us(3), fake.pulse_us(4))
        board.set_pulses(1600, 1425)
        board.sync()
        assert (fake.pulse_us(3), fake.pulse_us(4)) == (1600, 1425)
    finally:
        board.close()
        fake.stop()
    pulses = [(sample.pin, sample.pulse_us) for sample in fake.pwm_log if sample.pin == 3]
    assert pulses == [(3, 1500.0), (3, 1700.0), (3, None), (3, 1500.0), (3, 1600.0), (3, 1500.0), (3, None)]


@needs_fake
def test_a_soft_close_from_the_board_sends_neutral_before_anything_else(
    board: IoioBoard, fake: FakeIoioBoard
) -> None:
    board.set_pulses(1700, 1600)
    board.sync()
    fake.inject(bytes([proto.BoardOp.SOFT_CLOSE]))  # one byte: b"\x1d", the fuzz suite's old failure
    assert wait_for(lambda: (fake.pulse_us(3), fake.pulse_us(4)) == (1500.0, 1500.0))
    assert board.commanded_us == (1500, 1500)


@needs_fake
@pytest.mark.filterwarnings("error::pytest.PytestUnhandledThreadExceptionWarning")  # the hang-up's OSError
def test_a_clean_close_against_a_board_that_hangs_up_logs_no_link_loss(
    caplog: pytest.LogCaptureFixture,
) -> None:
    fake = FakeIoioBoard(hangs_up_on_soft_close=True)
    fake.start()
    board = IoioBoard(IoioConfig(url=fake.port))
    try:
        board.open()
        board.set_pulses(1700, 1500)
        board.sync()
        closing_s = _clock.now()
        with caplog.at_level(logging.DEBUG):
            board.close()
        assert _clock.now() - closing_s < 0.5  # no wait for an echo the hang-up swallowed
    finally:
        fake.stop()
    messages = [record.getMessage() for record in caplog.records]
    assert not [m for m in messages if "link lost" in m or "soft close failed" in m], messages
    assert board.state is LinkState.CLOSED


@needs_fake
def test_board_reset_reruns_setup_before_accepting_commands(board: IoioBoard, fake: FakeIoioBoard) -> None:
    board.set_pulses(1700, 1500)
    board.sync()
    fake.reset_board()
    assert wait_for(lambda: fake.sessions == 2 and fake.sampled_pins == (42, 43, 44))
    assert wait_for(lambda: board.state is LinkState.READY)
    assert board.commanded_us == (1500, 1500)
    board.set_pulses(1600, 1400)
    board.sync()
    assert (fake.pulse_us(3), fake.pulse_us(4)) == (1600, 1400)


@needs_fake
def test_corrupt_board_stream_goes_neutral_and_starts_a_new_session(
    board: IoioBoard, fake: FakeIoioBoard, caplog: pytest.LogCaptureFixture
) -> None:
    board.set_pulses(1700, 1500)
    board.sync()
    with caplog.at_level(logging.ERROR):
        fake.inject(b"\x99")
        assert wait_for(lambda: fake.sessions == 2)
    assert wait_for(lambda: board.state is LinkState.READY)
    assert fake.pulse_us(3) == 1500
    assert any("0x99" in record.getMessage() for record in caplog.records)


@needs_fake
def test_close_leaves_neutral_then_soft_closes(config: IoioConfig, fake: FakeIoioBoard) -> None:
    board = IoioBoard(config)
    board.open()
    board.set_pulses(1700, 1600)
    board.close()
    opcodes = [command.opcode for command in fake.received]
    assert opcodes[-1] == proto.HostOp.SOFT_CLOSE
    last_duties = [c for c in fake.received if c.opcode == proto.HostOp.SET_PWM_DUTY_CYCLE][-2:]
    timing = proto.PwmTiming.for_frequency(50)
    decoded = [timing.pulse_for_duty(int.from_bytes(c.args[1:], "little"), 0) for c in last_duties]
    assert decoded == [1500.0, 1500.0]
    assert board.state is LinkState.CLOSED


@needs_fake
def test_fake_closes_and_soft_resets_on_a_malformed_command(fake: FakeIoioBoard) -> None:
    with serial.serial_for_url(fake.port, timeout=1.0) as port:
        assert port.read(29)[:5] == b"\x00IOIO"
        port.write(b"\x24")  # no such message type
        assert port.read(29)[:5] == b"\x00IOIO"  # closed, reset, reopened: a new greeting
    assert fake.protocol_errors == 1
    assert fake.sessions == 2


@needs_fake
def test_missing_greeting_times_out_naming_it() -> None:
    silent = FakeIoioBoard(connect_delay_s=30.0)
    silent.start()
    try:
        with pytest.raises(DriverTimeout, match="ESTABLISH_CONNECTION"):
            IoioBoard(IoioConfig(url=silent.port, handshake_timeout_s=0.2)).open()
    finally:
        silent.stop()


@needs_fake
def test_unsupported_interface_is_refused() -> None:
    old = FakeIoioBoard(supports_interface=False, firmware_id="IOIO0311")
    old.start()
    try:
        with pytest.raises(DriverError, match="'IOIO0311' does not support interface 'IOIO0005'"):
            IoioBoard(IoioConfig(url=old.port)).open()
    finally:
        old.stop()


def test_unopenable_port_names_it() -> None:
    with pytest.raises(DriverError, match="/dev/nonexistent-ioio: cannot open"):
        IoioBoard(IoioConfig(url="/dev/nonexistent-ioio")).open()


@needs_fake
def test_robot_driver_goes_neutral_when_the_loop_raises(config: IoioConfig, fake: FakeIoioBoard) -> None:
    fake.set_sonar_inches(43, 100.0)
    driver = RobotDriver(IoioBoard(config))
    driver.setup()
    try:
        with pytest.raises(RuntimeError, match="behaviour blew up"):
            try:
                driver.command(MotorCommand(1700, 1575))
                assert wait_for(lambda: driver.read().sonar is not None)
                snapshot = driver.read()
                assert snapshot.sonar is not None
                assert snapshot.sonar.centre_m == pytest.approx(100 * 0.0254, abs=0.02)
                raise RuntimeError("behaviour blew up")
            finally:
                driver.stop()
        assert wait_for(lambda: fake.pulse_us(3) == 1500 and fake.pulse_us(4) == 1500)
    finally:
        driver.close()


def test_doctor_prints_ids_and_leaves_neutral(config: IoioConfig) -> None:
    app = Typer()
    doctor.register(app)
    app.command("noop")(lambda: None)  # a second command keeps `doctor` a named subcommand
    result = CliRunner().invoke(app, ["doctor", "--port", config.url])
    assert result.exit_code == 0, result.output
    assert "firmware" in result.output
    assert "sonars" in result.output
    assert "motors neutral" in result.output


def test_doctor_reports_an_unreachable_board_in_one_line() -> None:
    app = Typer()
    doctor.register(app)
    app.command("noop")(lambda: None)
    result = CliRunner().invoke(app, ["doctor", "--port", "/dev/nonexistent-ioio"])
    assert result.exit_code == 1
    assert "cannot open the port" in result.output


@needs_fake
def test_robot_driver_reads_phone_sensors_with_true_heading(config: IoioConfig, fake: FakeIoioBoard) -> None:
    bridge = PhoneBridge(PhoneBridgeConfig(token="robot-token", port=0))
    board = IoioBoard(config)
    sensors = SensorRoles(gps=bridge, heading=bridge, camera=bridge, sonar=IoioSonars(board))
    driver = RobotDriver(board, sensors, survey_date=dt.date(2026, 6, 1))
    driver.setup()
    try:
        phone = FakeBridgePhone(bridge.address, "robot-token")
        phone.send_gps(33.6456, -117.8428, 4.0)  # Irvine: declination about +11.2 deg
        phone.send_heading(350.0)
        assert wait_for(lambda: driver.read().heading is not None)
        first, second = driver.read(), driver.read()
        assert first.heading is not None and first.heading.magnetic_deg == pytest.approx(350.0)
        assert first.heading.true_deg == pytest.approx(350.0 + 11.2 - 360.0, abs=0.5)
        assert first.gps is not None and second.gps is not None
        assert second.gps.fresh is False  # the same fix, held
        phone.close()  # the session ends: its fix and heading go with it
        assert wait_for(lambda: (snapshot := driver.read()).gps is None and snapshot.heading is None)
    finally:
        driver.close()
    assert fake.pulse_us(3) in (1500.0, None)
